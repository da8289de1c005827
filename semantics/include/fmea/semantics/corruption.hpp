// Prior-corruption operators of section IV-G (Table VI), used to build mis-specified priors.
//
// Each operator is seeded (std::mt19937_64) and reports every entry it changed. Operators keep
// rows stochastic. Link flips swap two supported entries within a row, so structural zeros stay
// zeros; permutations move whole rows or columns, and with them the support.
#pragma once

#include "fmea/semantics/tables.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace fmea::semantics {

enum class CorruptionKind {
  kLinkFlip,    // swap two entries in k rows of w_cm and/or w_me ("sparse flips")
  kSeverity,    // rescale severities by log-uniform factors in [1/f, f]
  kRowPerm,     // permute rows of P0(M|C): causes get each other's mode distributions
  kColumnPerm,  // permute columns of P0(E|M): effects relabelled
  kJoint,       // all of the above, in that order
};

// "link-flip", "severity", "row-perm", "col-perm", "joint".
std::string_view to_string(CorruptionKind kind);
// Parses the names above; throws std::invalid_argument naming the accepted ones.
CorruptionKind parse_corruption_kind(std::string_view name);

struct CorruptionOptions {
  std::uint64_t seed = 0;
  // kLinkFlip: number of rows (drawn over the rows of both tables with >= 2 supported entries).
  int flip_rows = 3;
  // kSeverity: factors log-uniform in [1/severity_factor, severity_factor]; > 1.
  double severity_factor = 4.0;
  // kRowPerm / kColumnPerm: how many rows / columns take part (0 = all); the permutation moves
  // every one of them (a derangement).
  int permute_count = 0;

  bool is_valid(std::string* error) const;
};

struct ChangedEntry {
  std::string table;  // "w_cm", "w_me" or "severity"
  int row = 0;
  int col = 0;        // 0 for severity
  double before = 0.0;
  double after = 0.0;
};

struct CorruptionResult {
  Tables tables;
  std::vector<ChangedEntry> changed;
  std::string description;  // e.g. "row-perm: causes 0<-3 3<-1 1<-0"
};

// The name of a corrupted copy of graph `source`: "<source>-<kind>-seed<seed>", as `fmeanet graph
// corrupt` and `fmeanet reproduce` name what they write (corrupt() itself keeps the schema).
std::string corrupted_name(const std::string& source, CorruptionKind kind, std::uint64_t seed);

// Throws std::invalid_argument if options are invalid or the tables too small for the operator.
CorruptionResult corrupt(const Tables& tables, CorruptionKind kind,
                         const CorruptionOptions& options);

}  // namespace fmea::semantics
