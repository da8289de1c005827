// Tables: the dense view of an FmeaGraph that inference, calibration and the policy use.
//
//   w_cm      |C| x |M|, row c is P(M | c)
//   w_me      |M| x |E|, row m is P(E | m)
//   severity  |E|, severity of each effect (>= 0)
//
// Rows are stochastic. `cm_support` / `me_support` mark the links the graph declares: an entry
// outside the support is a structural zero and stays exactly zero under calibration.
#pragma once

#include "fmea/semantics/graph.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace fmea::semantics {

using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vector = Eigen::VectorXd;
using Support = Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Names and labels of the nodes, in table order; shared by tables, events and reports.
struct Schema {
  std::string name;
  std::vector<std::string> cause_ids, mode_ids, effect_ids;
  std::vector<std::string> cause_labels, mode_labels, effect_labels;  // "" where none

  int num_causes() const { return static_cast<int>(cause_ids.size()); }
  int num_modes() const { return static_cast<int>(mode_ids.size()); }
  int num_effects() const { return static_cast<int>(effect_ids.size()); }
  // Index of an id in its list, or nullopt.
  std::optional<int> cause_index(const std::string& id) const;
  std::optional<int> mode_index(const std::string& id) const;
  std::optional<int> effect_index(const std::string& id) const;
  // Same cause, mode and effect ids in the same order (names and labels may differ).
  bool same_nodes(const Schema& other) const {
    return cause_ids == other.cause_ids && mode_ids == other.mode_ids &&
           effect_ids == other.effect_ids;
  }
  bool operator==(const Schema&) const = default;
};

struct Tables {
  Schema schema;
  Matrix w_cm;
  Matrix w_me;
  Vector severity;
  Support cm_support;
  Support me_support;

  int num_causes() const { return static_cast<int>(w_cm.rows()); }
  int num_modes() const { return static_cast<int>(w_cm.cols()); }
  int num_effects() const { return static_cast<int>(w_me.cols()); }

  // Expected severity of each cause: w_cm * w_me * severity (|C|). The paper's risk weight w_k.
  Vector cause_severity() const;

  // Empty string if consistent; otherwise what is wrong (shapes, support, row sums beyond `tol`,
  // negative entries, severities), or why `tol` is no tolerance (is_valid_tolerance).
  std::string check(double tol = 1e-6) const;
};

// The most entries |C||M| + |M||E| tables_from_graph allocates (2^26: about 600 MB with the
// support masks). The tables are dense; a larger graph is refused with the size it would need.
inline constexpr long long kMaxDenseTableEntries = 1ll << 26;

// Dense tables of a validated graph (throws GraphError if it does not validate, or if the tables
// would exceed kMaxDenseTableEntries, naming the size). Time linear in nodes + links + entries.
Tables tables_from_graph(const FmeaGraph& graph);

// A graph with the schema, severities and the supported entries of `tables` as links. Entries
// outside the support are dropped; supported entries that became 0 are kept as links with p = 0.
FmeaGraph graph_from_tables(const Tables& tables);

// Tables with the same schema and support, w_cm/w_me rows uniform over the support.
Tables uniform_tables(const Tables& like);

}  // namespace fmea::semantics
