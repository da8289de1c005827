#include "fmea/semantics/presets.hpp"

#include "fmea/semantics/json_io.hpp"
#include "preset_data.hpp"

namespace fmea::semantics {

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  for (const auto& [name, text] : internal::preset_table()) names.push_back(name);
  return names;
}

std::optional<std::string> preset_json(const std::string& name) {
  for (const auto& [n, text] : internal::preset_table()) {
    if (n == name) return text;
  }
  return std::nullopt;
}

FmeaGraph load_preset(const std::string& name) {
  auto text = preset_json(name);
  if (!text) {
    std::string names;
    for (const auto& n : preset_names()) names += (names.empty() ? "" : ", ") + n;
    throw GraphError({"unknown preset '" + name + "' (presets: " + names + ")"});
  }
  return parse_graph(*text, "preset " + name);
}

}  // namespace fmea::semantics
