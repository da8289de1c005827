#include "fmea/semantics/suggest.hpp"

#include <algorithm>

namespace fmea::semantics {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  // Rows i - 2, i - 1 and i of the (|a| + 1) x (|b| + 1) table of distances between prefixes.
  std::vector<std::size_t> two_up(b.size() + 1), up(b.size() + 1), row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) up[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      row[j] = std::min({up[j] + 1, row[j - 1] + 1, up[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        row[j] = std::min(row[j], two_up[j - 2] + 1);  // "ab" <-> "ba"
      }
    }
    std::swap(two_up, up);
    std::swap(up, row);
  }
  return up[b.size()];
}

std::optional<std::string> closest_name(std::string_view word,
                                        const std::vector<std::string>& names) {
  const std::string* best = nullptr;
  std::size_t best_distance = 0;
  for (const std::string& name : names) {
    const std::size_t d = edit_distance(word, name);
    if (d == 0) return std::nullopt;
    if (!best || d < best_distance) {
      best = &name;
      best_distance = d;
    }
  }
  if (!best || best_distance > 3) return std::nullopt;
  const std::string_view name = *best;
  const bool prefix = word.starts_with(name) || name.starts_with(word);  // "num" for "n"
  if (best_distance > std::max<std::size_t>(1, word.size() / 3) && !prefix) return std::nullopt;
  return *best;
}

}  // namespace fmea::semantics
