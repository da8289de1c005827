#include "fmea/semantics/corruption.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

namespace fmea::semantics {
namespace {

// A uniformly drawn permutation of 0..n-1 with no fixed point (n >= 2), by rejection.
std::vector<int> derangement(int n, std::mt19937_64& rng) {
  std::vector<int> p(n);
  while (true) {
    std::iota(p.begin(), p.end(), 0);
    std::shuffle(p.begin(), p.end(), rng);
    bool fixed = false;
    for (int i = 0; i < n; ++i) fixed = fixed || p[i] == i;
    if (!fixed) return p;
  }
}

// k distinct indices of 0..n-1 in increasing order.
std::vector<int> choose(int n, int k, std::mt19937_64& rng) {
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  std::shuffle(all.begin(), all.end(), rng);
  all.resize(k);
  std::sort(all.begin(), all.end());
  return all;
}

void record_diff(const Matrix& before, const Matrix& after, const char* name,
                 std::vector<ChangedEntry>* changed) {
  for (Eigen::Index r = 0; r < before.rows(); ++r) {
    for (Eigen::Index c = 0; c < before.cols(); ++c) {
      if (before(r, c) != after(r, c)) {
        changed->push_back({name, static_cast<int>(r), static_cast<int>(c), before(r, c),
                            after(r, c)});
      }
    }
  }
}

std::string link_flip(Tables& t, const CorruptionOptions& o, std::mt19937_64& rng) {
  struct RowRef {
    bool cm;
    int row;
  };
  std::vector<RowRef> rows;
  for (int r = 0; r < t.w_cm.rows(); ++r) {
    if (t.cm_support.row(r).count() >= 2) rows.push_back({true, r});
  }
  for (int r = 0; r < t.w_me.rows(); ++r) {
    if (t.me_support.row(r).count() >= 2) rows.push_back({false, r});
  }
  if (static_cast<int>(rows.size()) < o.flip_rows) {
    throw std::invalid_argument("link-flip: flip_rows = " + std::to_string(o.flip_rows) +
                                " but only " + std::to_string(rows.size()) +
                                " rows have two or more links");
  }
  std::ostringstream d;
  d << "link-flip:";
  for (int i : choose(static_cast<int>(rows.size()), o.flip_rows, rng)) {
    const RowRef ref = rows[i];
    Matrix& w = ref.cm ? t.w_cm : t.w_me;
    const Support& s = ref.cm ? t.cm_support : t.me_support;
    std::vector<int> cols;
    for (int c = 0; c < w.cols(); ++c) {
      if (s(ref.row, c)) cols.push_back(c);
    }
    // Swap two supported entries that differ, so the flip changes something where it can.
    std::vector<std::pair<int, int>> pairs;
    for (std::size_t a = 0; a < cols.size(); ++a) {
      for (std::size_t b = a + 1; b < cols.size(); ++b) {
        if (w(ref.row, cols[a]) != w(ref.row, cols[b])) pairs.emplace_back(cols[a], cols[b]);
      }
    }
    if (pairs.empty()) continue;
    const auto [x, y] = pairs[std::uniform_int_distribution<std::size_t>(0, pairs.size() - 1)(rng)];
    std::swap(w(ref.row, x), w(ref.row, y));
    const auto& ids_r = ref.cm ? t.schema.cause_ids : t.schema.mode_ids;
    const auto& ids_c = ref.cm ? t.schema.mode_ids : t.schema.effect_ids;
    d << " " << (ref.cm ? "w_cm" : "w_me") << "[" << ids_r[ref.row] << "] " << ids_c[x] << "<->"
      << ids_c[y] << ";";
  }
  return d.str();
}

std::string severity_scale(Tables& t, const CorruptionOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-std::log(o.severity_factor),
                                           std::log(o.severity_factor));
  std::ostringstream d;
  d << "severity:";
  for (Eigen::Index e = 0; e < t.severity.size(); ++e) {
    const double f = std::exp(u(rng));
    // A written graph must read back: an overflow to inf would be written as null.
    if (!std::isfinite(t.severity[e] * f)) {
      std::ostringstream o;
      o << "severity: effect '" << t.schema.effect_ids[e] << "' has severity " << t.severity[e]
        << ", which times " << f << " is not a finite number";
      throw std::invalid_argument(o.str());
    }
    t.severity[e] *= f;
    d << " " << t.schema.effect_ids[e] << " x" << f << ";";
  }
  return d.str();
}

std::string permute_rows(Tables& t, const CorruptionOptions& o, std::mt19937_64& rng) {
  const int n = t.num_causes();
  const int k = o.permute_count == 0 ? n : o.permute_count;
  if (k < 2 || k > n) {
    throw std::invalid_argument("row-perm: needs 2 <= permute_count <= " + std::to_string(n) +
                                " causes, got " + std::to_string(k));
  }
  const auto rows = choose(n, k, rng);
  const auto perm = derangement(k, rng);
  const Matrix w = t.w_cm;
  const Support s = t.cm_support;
  std::ostringstream d;
  d << "row-perm:";
  for (int i = 0; i < k; ++i) {
    t.w_cm.row(rows[i]) = w.row(rows[perm[i]]);
    t.cm_support.row(rows[i]) = s.row(rows[perm[i]]);
    d << " " << t.schema.cause_ids[rows[i]] << "<-" << t.schema.cause_ids[rows[perm[i]]] << ";";
  }
  return d.str();
}

std::string permute_columns(Tables& t, const CorruptionOptions& o, std::mt19937_64& rng) {
  const int n = t.num_effects();
  const int k = o.permute_count == 0 ? n : o.permute_count;
  if (k < 2 || k > n) {
    throw std::invalid_argument("col-perm: needs 2 <= permute_count <= " + std::to_string(n) +
                                " effects, got " + std::to_string(k));
  }
  const auto cols = choose(n, k, rng);
  const auto perm = derangement(k, rng);
  const Matrix w = t.w_me;
  const Support s = t.me_support;
  std::ostringstream d;
  d << "col-perm:";
  for (int i = 0; i < k; ++i) {
    t.w_me.col(cols[i]) = w.col(cols[perm[i]]);
    t.me_support.col(cols[i]) = s.col(cols[perm[i]]);
    d << " " << t.schema.effect_ids[cols[i]] << "<-" << t.schema.effect_ids[cols[perm[i]]] << ";";
  }
  return d.str();
}

}  // namespace

std::string_view to_string(CorruptionKind kind) {
  switch (kind) {
    case CorruptionKind::kLinkFlip:
      return "link-flip";
    case CorruptionKind::kSeverity:
      return "severity";
    case CorruptionKind::kRowPerm:
      return "row-perm";
    case CorruptionKind::kColumnPerm:
      return "col-perm";
    case CorruptionKind::kJoint:
      return "joint";
  }
  return "?";
}

CorruptionKind parse_corruption_kind(std::string_view name) {
  for (auto k : {CorruptionKind::kLinkFlip, CorruptionKind::kSeverity, CorruptionKind::kRowPerm,
                 CorruptionKind::kColumnPerm, CorruptionKind::kJoint}) {
    if (to_string(k) == name) return k;
  }
  throw std::invalid_argument("unknown corruption kind '" + std::string(name) +
                              "' (expected link-flip, severity, row-perm, col-perm or joint)");
}

bool CorruptionOptions::is_valid(std::string* error) const {
  if (flip_rows < 1) {
    *error = "flip_rows must be >= 1, got " + std::to_string(flip_rows);
    return false;
  }
  if (!(severity_factor > 1.0) || !std::isfinite(severity_factor)) {
    *error = "severity_factor must be finite and > 1, got " + std::to_string(severity_factor);
    return false;
  }
  if (permute_count < 0 || permute_count == 1) {
    *error = "permute_count must be 0 (all) or >= 2, got " + std::to_string(permute_count);
    return false;
  }
  return true;
}

CorruptionResult corrupt(const Tables& tables, CorruptionKind kind,
                         const CorruptionOptions& options) {
  std::string error;
  if (!options.is_valid(&error)) throw std::invalid_argument("corruption options: " + error);
  std::mt19937_64 rng(options.seed);
  CorruptionResult result;
  result.tables = tables;
  Tables& t = result.tables;
  std::vector<std::string> parts;
  if (kind == CorruptionKind::kLinkFlip || kind == CorruptionKind::kJoint) {
    parts.push_back(link_flip(t, options, rng));
  }
  if (kind == CorruptionKind::kSeverity || kind == CorruptionKind::kJoint) {
    parts.push_back(severity_scale(t, options, rng));
  }
  if (kind == CorruptionKind::kRowPerm || kind == CorruptionKind::kJoint) {
    parts.push_back(permute_rows(t, options, rng));
  }
  if (kind == CorruptionKind::kColumnPerm || kind == CorruptionKind::kJoint) {
    parts.push_back(permute_columns(t, options, rng));
  }
  for (const auto& p : parts) result.description += (result.description.empty() ? "" : " ") + p;
  record_diff(tables.w_cm, t.w_cm, "w_cm", &result.changed);
  record_diff(tables.w_me, t.w_me, "w_me", &result.changed);
  record_diff(tables.severity, t.severity, "severity", &result.changed);
  return result;
}

std::string corrupted_name(const std::string& source, CorruptionKind kind, std::uint64_t seed) {
  return source + "-" + std::string(to_string(kind)) + "-seed" + std::to_string(seed);
}

}  // namespace fmea::semantics
