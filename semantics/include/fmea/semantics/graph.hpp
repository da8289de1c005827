// FmeaGraph: a typed cause -> failure mode -> effect DAG.
//
// Vertices are causes, modes or effects; edges go only Cause->Mode and Mode->Effect and carry a
// conditional probability P(mode | cause) or P(effect | mode). Each effect has a severity >= 0.
// An absent edge is a structural zero: calibration keeps it at zero.
//
// Declaration reads like a small probabilistic program:
//
//   fmea::semantics::FmeaGraph g("rover");
//   auto slip = g.mode("slip");
//   auto delay = g.effect("delay", 0.05);
//   g.cause("slippery_terrain").leads_to(slip, 0.7);
//   slip.leads_to(delay, 1.0);
//   g.validate();  // throws GraphError naming every problem
//
// Node ids match [a-z][a-z0-9_]* and are unique over all kinds. Causes, modes and effects keep
// their declaration order, which is the row/column order of the dense Tables.
#pragma once

#include <boost/graph/adjacency_list.hpp>

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace fmea::semantics {

enum class NodeKind { kCause, kMode, kEffect };

// "cause", "mode" or "effect".
std::string_view to_string(NodeKind kind);

struct NodeProperties {
  NodeKind kind = NodeKind::kCause;
  std::string id;
  std::string label;      // optional human label; empty when not given
  double severity = 0.0;  // effects only
};

struct LinkProperties {
  double p = 0.0;  // P(to | from)
  // FMEA detection rating D (1-10) of the controls for this cause -> mode link, 0 = not rated.
  // Only cause -> mode links carry one; it is data for worksheets (RPN, action priority), never
  // used by inference or calibration.
  int detection = 0;
};

using BoostGraph = boost::adjacency_list<boost::vecS, boost::vecS, boost::bidirectionalS,
                                         NodeProperties, LinkProperties>;
using Vertex = BoostGraph::vertex_descriptor;

// Every problem found in a user-declared graph, one per line in what(). `problems()` gives them
// one by one, each naming the source (file name or graph name), the node or link and the issue.
class GraphError : public std::runtime_error {
 public:
  explicit GraphError(std::vector<std::string> problems);
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

// True if `id` matches [a-z][a-z0-9_]*.
bool is_valid_id(std::string_view id);

class FmeaGraph;

// A handle to one node of a graph under construction. Cheap to copy; valid while the graph lives.
class NodeRef {
 public:
  NodeRef(FmeaGraph* graph, Vertex v) : graph_(graph), vertex_(v) {}
  // Adds the link this -> to with probability p and returns *this, so calls chain:
  //   g.cause("loose_gravel").leads_to(slip, 0.2).leads_to(stall, 0.8);
  NodeRef& leads_to(const NodeRef& to, double p);
  Vertex vertex() const { return vertex_; }
  const std::string& id() const;

 private:
  FmeaGraph* graph_;
  Vertex vertex_;
};

// A tolerance on |sum - 1| of a distribution (a row of a table, a belief over causes): true if
// `value` is finite and in [0, 1) (1 would accept a row of zeros); otherwise false with
// "<name> = <value>, expected a finite number in [0, 1)" in *error. Shared by ValidateOptions,
// EventLogOptions and the Python bindings' tolerance arguments.
bool is_valid_tolerance(double value, const char* name, std::string* error);

struct ValidateOptions {
  // Tolerance on |sum of outgoing p - 1| for every cause and mode.
  double row_sum_tolerance = 1e-6;

  // is_valid_tolerance(row_sum_tolerance); validate() throws std::invalid_argument otherwise.
  bool is_valid(std::string* error) const;
};

class FmeaGraph {
 public:
  explicit FmeaGraph(std::string name = "");

  // Get-or-create a node of that kind. A second call with the same id returns the same node (a
  // non-empty label replaces the old one). An id already used by a node of another kind, or an
  // id that is not [a-z][a-z0-9_]*, throws GraphError.
  NodeRef cause(std::string_view id, std::string_view label = "");
  NodeRef mode(std::string_view id, std::string_view label = "");
  NodeRef effect(std::string_view id, double severity, std::string_view label = "");
  // The effect `id` if it exists (its severity unchanged); throws GraphError otherwise.
  NodeRef effect(std::string_view id);

  // Adds the link from -> to. Any kinds are accepted here so that validate() can report wrong
  // kinds and cycles with names; a second link between the same pair throws GraphError.
  void link(Vertex from, Vertex to, double p);
  // The same by id; unknown ids throw GraphError.
  void link(std::string_view from, std::string_view to, double p);

  // Throws GraphError listing every problem: empty graph, wrong link kinds, cycles, p that is
  // negative, NaN or above 1, rows whose sum is off (with the sum), causes or modes with no
  // outgoing link, negative or non-finite severities.
  void validate(const ValidateOptions& options = {}) const;

  // Rescales the outgoing p of every cause and mode to sum to 1 (rows summing to 0 are left for
  // validate() to report).
  void normalize_rows();

  const std::string& name() const { return name_; }
  void set_name(std::string name) { name_ = std::move(name); }
  // Where the graph came from (a file name), used as the prefix of error messages.
  const std::string& source() const { return source_; }
  void set_source(std::string source) { source_ = std::move(source); }

  // Nodes of one kind in declaration order.
  const std::vector<Vertex>& causes() const { return causes_; }
  const std::vector<Vertex>& modes() const { return modes_; }
  const std::vector<Vertex>& effects() const { return effects_; }
  // The node with this id, in O(1) (a hash index kept beside the graph).
  std::optional<Vertex> find(std::string_view id) const;
  const NodeProperties& node(Vertex v) const { return graph_[v]; }
  // P(to | from), or nullopt for a structural zero.
  std::optional<double> link_p(Vertex from, Vertex to) const;
  // The detection rating of the link from -> to (0 = not rated); throws GraphError if there is
  // no such link. set_detection takes 0..10.
  int link_detection(Vertex from, Vertex to) const;
  void set_detection(Vertex from, Vertex to, int detection);
  std::size_t num_links() const { return boost::num_edges(graph_); }

  const BoostGraph& boost_graph() const { return graph_; }

  // Graphviz DOT, through boost::write_graphviz: causes as boxes, modes as ellipses, effects as
  // octagons labelled with their severity, links labelled with p.
  std::string to_dot() const;

  // Same nodes (ids, labels, kinds, order, severities) and links with the same p and detection.
  bool operator==(const FmeaGraph& other) const;

 private:
  NodeRef add_node(NodeKind kind, std::string_view id, std::string_view label, double severity,
                   bool set_severity);
  std::string where() const;

  std::string name_;
  std::string source_;
  // Hashes string_view and string alike, so find() looks up without building a std::string.
  struct IdHash {
    using is_transparent = void;
    std::size_t operator()(std::string_view s) const { return std::hash<std::string_view>{}(s); }
  };

  BoostGraph graph_;
  std::vector<Vertex> causes_, modes_, effects_;
  std::unordered_map<std::string, Vertex, IdHash, std::equal_to<>> index_;
};

}  // namespace fmea::semantics
