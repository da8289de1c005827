#include "fmea/semantics/graph.hpp"

#include <boost/graph/graphviz.hpp>
#include <boost/graph/topological_sort.hpp>

#include <algorithm>
#include <iterator>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

namespace fmea::semantics {
namespace {

std::string join_lines(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) {
    if (!out.empty()) out += '\n';
    out += l;
  }
  return out;
}

std::string fmt(double x) {
  std::ostringstream s;
  s << std::setprecision(10) << x;
  return s.str();
}

// Finds one directed cycle and returns its vertices in order (empty if none).
std::vector<Vertex> find_cycle(const BoostGraph& g) {
  const auto n = boost::num_vertices(g);
  std::vector<int> color(n, 0);  // 0 white, 1 on stack, 2 done
  std::vector<Vertex> parent(n);
  std::vector<Vertex> cycle;
  for (Vertex start = 0; start < n && cycle.empty(); ++start) {
    if (color[start] != 0) continue;
    // Iterative DFS keeping the out-edge iterator per frame.
    std::vector<std::pair<Vertex, BoostGraph::out_edge_iterator>> stack;
    color[start] = 1;
    stack.emplace_back(start, boost::out_edges(start, g).first);
    while (!stack.empty() && cycle.empty()) {
      auto& [v, it] = stack.back();
      if (it == boost::out_edges(v, g).second) {
        color[v] = 2;
        stack.pop_back();
        continue;
      }
      const Vertex w = boost::target(*it, g);
      ++it;
      if (color[w] == 1) {
        for (auto f = stack.rbegin(); f != stack.rend(); ++f) {
          cycle.push_back(f->first);
          if (f->first == w) break;
        }
        std::reverse(cycle.begin(), cycle.end());
      } else if (color[w] == 0) {
        color[w] = 1;
        stack.emplace_back(w, boost::out_edges(w, g).first);
      }
    }
  }
  return cycle;
}

// `text` as the inside of a DOT double-quoted string: quotes and backslashes escaped (a backslash
// would start a DOT escape like \N), line breaks as \n, other control bytes dropped, so a label
// can never end the string and inject statements.
std::string dot_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (ch == '\n') {
      out += "\\n";
    } else if (static_cast<unsigned char>(ch) >= 0x20 && ch != 0x7f) {
      out += ch;
    }
  }
  return out;
}

}  // namespace

std::string_view to_string(NodeKind kind) {
  switch (kind) {
    case NodeKind::kCause:
      return "cause";
    case NodeKind::kMode:
      return "mode";
    case NodeKind::kEffect:
      return "effect";
  }
  return "?";
}

GraphError::GraphError(std::vector<std::string> problems)
    : std::runtime_error(join_lines(problems)), problems_(std::move(problems)) {}

bool is_valid_id(std::string_view id) {
  if (id.empty() || id.front() < 'a' || id.front() > 'z') return false;
  return std::all_of(id.begin(), id.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_';
  });
}

NodeRef& NodeRef::leads_to(const NodeRef& to, double p) {
  graph_->link(vertex_, to.vertex(), p);
  return *this;
}

const std::string& NodeRef::id() const { return graph_->node(vertex_).id; }

FmeaGraph::FmeaGraph(std::string name) : name_(std::move(name)) {}

std::string FmeaGraph::where() const {
  if (!source_.empty()) return source_;
  return name_.empty() ? std::string("graph") : "graph '" + name_ + "'";
}

NodeRef FmeaGraph::add_node(NodeKind kind, std::string_view id, std::string_view label,
                            double severity, bool set_severity) {
  if (!is_valid_id(id)) {
    throw GraphError({where() + ": " + std::string(to_string(kind)) + " id '" + std::string(id) +
                      "' is not valid: expected [a-z][a-z0-9_]*"});
  }
  // One hash lookup: claim the id for the vertex about to be added, or find its node.
  const auto [slot, inserted] = index_.try_emplace(std::string(id), boost::num_vertices(graph_));
  if (!inserted) {
    const Vertex existing = slot->second;
    auto& props = graph_[existing];
    if (props.kind != kind) {
      throw GraphError({where() + ": id '" + std::string(id) + "' is already a " +
                        std::string(to_string(props.kind)) + ", cannot also be a " +
                        std::string(to_string(kind))});
    }
    if (!label.empty()) props.label = std::string(label);
    if (set_severity) props.severity = severity;
    return NodeRef(this, existing);
  }
  NodeProperties props;
  props.kind = kind;
  props.id = std::string(id);
  props.label = std::string(label);
  props.severity = set_severity ? severity : 0.0;
  const Vertex v = boost::add_vertex(std::move(props), graph_);
  switch (kind) {
    case NodeKind::kCause:
      causes_.push_back(v);
      break;
    case NodeKind::kMode:
      modes_.push_back(v);
      break;
    case NodeKind::kEffect:
      effects_.push_back(v);
      break;
  }
  return NodeRef(this, v);
}

NodeRef FmeaGraph::cause(std::string_view id, std::string_view label) {
  return add_node(NodeKind::kCause, id, label, 0.0, false);
}
NodeRef FmeaGraph::mode(std::string_view id, std::string_view label) {
  return add_node(NodeKind::kMode, id, label, 0.0, false);
}
NodeRef FmeaGraph::effect(std::string_view id, double severity, std::string_view label) {
  return add_node(NodeKind::kEffect, id, label, severity, true);
}
NodeRef FmeaGraph::effect(std::string_view id) {
  auto v = find(id);
  if (!v || graph_[*v].kind != NodeKind::kEffect) {
    throw GraphError({where() + ": no effect '" + std::string(id) + "'"});
  }
  return NodeRef(this, *v);
}

std::optional<Vertex> FmeaGraph::find(std::string_view id) const {
  if (auto it = index_.find(id); it != index_.end()) return it->second;
  return std::nullopt;
}

void FmeaGraph::link(Vertex from, Vertex to, double p) {
  if (boost::edge(from, to, graph_).second) {
    throw GraphError({where() + ": link " + graph_[from].id + " -> " + graph_[to].id +
                      " is declared twice"});
  }
  boost::add_edge(from, to, LinkProperties{p}, graph_);
}

void FmeaGraph::link(std::string_view from, std::string_view to, double p) {
  auto f = find(from);
  auto t = find(to);
  std::vector<std::string> problems;
  if (!f) problems.push_back(where() + ": link " + std::string(from) + " -> " + std::string(to) +
                             ": unknown id '" + std::string(from) + "'");
  if (!t) problems.push_back(where() + ": link " + std::string(from) + " -> " + std::string(to) +
                             ": unknown id '" + std::string(to) + "'");
  if (!problems.empty()) throw GraphError(problems);
  link(*f, *t, p);
}

int FmeaGraph::link_detection(Vertex from, Vertex to) const {
  const auto [e, found] = boost::edge(from, to, graph_);
  if (!found) {
    throw GraphError({where() + ": no link " + graph_[from].id + " -> " + graph_[to].id});
  }
  return graph_[e].detection;
}

void FmeaGraph::set_detection(Vertex from, Vertex to, int detection) {
  const auto [e, found] = boost::edge(from, to, graph_);
  if (!found) {
    throw GraphError({where() + ": no link " + graph_[from].id + " -> " + graph_[to].id});
  }
  if (detection < 0 || detection > 10) {
    throw GraphError({where() + ": link " + graph_[from].id + " -> " + graph_[to].id +
                      ": detection " + std::to_string(detection) + ", expected 1..10 (0: none)"});
  }
  graph_[e].detection = detection;
}

std::optional<double> FmeaGraph::link_p(Vertex from, Vertex to) const {
  auto [e, found] = boost::edge(from, to, graph_);
  if (!found) return std::nullopt;
  return graph_[e].p;
}

void FmeaGraph::normalize_rows() {
  for (Vertex v = 0; v < boost::num_vertices(graph_); ++v) {
    double sum = 0.0;
    for (auto e : boost::make_iterator_range(boost::out_edges(v, graph_))) sum += graph_[e].p;
    if (sum > 0.0 && std::isfinite(sum)) {
      for (auto e : boost::make_iterator_range(boost::out_edges(v, graph_))) graph_[e].p /= sum;
    }
  }
}

bool is_valid_tolerance(double value, const char* name, std::string* error) {
  if (std::isfinite(value) && value >= 0.0 && value < 1.0) return true;
  *error = std::string(name) + " = " + fmt(value) + ", expected a finite number in [0, 1)";
  return false;
}

bool ValidateOptions::is_valid(std::string* error) const {
  return is_valid_tolerance(row_sum_tolerance, "row_sum_tolerance", error);
}

void FmeaGraph::validate(const ValidateOptions& options) const {
  if (std::string error; !options.is_valid(&error)) {
    throw std::invalid_argument("invalid ValidateOptions: " + error);
  }
  std::vector<std::string> problems;
  const std::string w = where();
  if (causes_.empty() || modes_.empty() || effects_.empty()) {
    problems.push_back(w + ": empty graph: needs at least one cause, one mode and one effect (has " +
                       std::to_string(causes_.size()) + " causes, " +
                       std::to_string(modes_.size()) + " modes, " +
                       std::to_string(effects_.size()) + " effects)");
  }

  try {
    std::vector<Vertex> order;
    boost::topological_sort(graph_, std::back_inserter(order));
  } catch (const boost::not_a_dag&) {
    const auto cycle = find_cycle(graph_);
    std::string path;
    for (Vertex v : cycle) path += graph_[v].id + " -> ";
    if (!cycle.empty()) path += graph_[cycle.front()].id;
    problems.push_back(w + ": cycle: " + path + " (the graph must be a DAG)");
  }

  for (auto e : boost::make_iterator_range(boost::edges(graph_))) {
    const auto& from = graph_[boost::source(e, graph_)];
    const auto& to = graph_[boost::target(e, graph_)];
    const std::string name = "link " + from.id + " -> " + to.id;
    const bool kind_ok = (from.kind == NodeKind::kCause && to.kind == NodeKind::kMode) ||
                         (from.kind == NodeKind::kMode && to.kind == NodeKind::kEffect);
    if (!kind_ok) {
      problems.push_back(w + ": " + name + ": a " + std::string(to_string(from.kind)) +
                         " cannot lead to a " + std::string(to_string(to.kind)) +
                         " (links go cause -> mode and mode -> effect)");
    }
    const double p = graph_[e].p;
    if (!std::isfinite(p) || p < 0.0 || p > 1.0) {
      problems.push_back(w + ": " + name + ": p = " + fmt(p) + " is not a probability in [0, 1]");
    }
  }

  auto check_rows = [&](const std::vector<Vertex>& nodes) {
    for (Vertex v : nodes) {
      const auto& props = graph_[v];
      if (boost::out_degree(v, graph_) == 0) {
        problems.push_back(w + ": " + std::string(to_string(props.kind)) + " '" + props.id +
                           "' has no outgoing link" +
                           (props.kind == NodeKind::kCause ? " (it must lead to some mode)"
                                                           : " (it must lead to some effect)"));
        continue;
      }
      double sum = 0.0;
      for (auto e : boost::make_iterator_range(boost::out_edges(v, graph_))) sum += graph_[e].p;
      if (!(std::abs(sum - 1.0) <= options.row_sum_tolerance)) {
        problems.push_back(w + ": " + std::string(to_string(props.kind)) + " '" + props.id +
                           "': outgoing p sum to " + fmt(sum) + ", expected 1 (within " +
                           fmt(options.row_sum_tolerance) +
                           "; set \"normalize\": true to rescale)");
      }
    }
  };
  check_rows(causes_);
  check_rows(modes_);

  for (Vertex v : effects_) {
    const auto& props = graph_[v];
    if (!std::isfinite(props.severity) || props.severity < 0.0) {
      problems.push_back(w + ": effect '" + props.id + "': severity " + fmt(props.severity) +
                         " must be finite and >= 0");
    }
  }
  if (!problems.empty()) throw GraphError(problems);
}

std::string FmeaGraph::to_dot() const {
  std::ostringstream out;
  auto vertex_writer = [this](std::ostream& os, Vertex v) {
    const auto& p = graph_[v];
    const std::string text = dot_escape(p.label.empty() ? p.id : p.label);
    switch (p.kind) {
      case NodeKind::kCause:
        os << "[label=\"" << text << "\", shape=box, style=filled, fillcolor=\"#dbe9f6\"]";
        break;
      case NodeKind::kMode:
        os << "[label=\"" << text << "\", shape=ellipse, style=filled, fillcolor=\"#fde9c8\"]";
        break;
      case NodeKind::kEffect:
        os << "[label=\"" << text << "\\nseverity " << fmt(p.severity)
           << "\", shape=octagon, style=filled, fillcolor=\"#f6d3d3\"]";
        break;
    }
  };
  auto edge_writer = [this](std::ostream& os, BoostGraph::edge_descriptor e) {
    os << "[label=\"" << fmt(graph_[e].p) << "\"]";
  };
  auto graph_writer = [this](std::ostream& os) {
    os << "rankdir=LR;\n";
    if (!name_.empty()) os << "label=\"" << dot_escape(name_) << "\";\n";
  };
  boost::write_graphviz(out, graph_, vertex_writer, edge_writer, graph_writer);
  return out.str();
}

bool FmeaGraph::operator==(const FmeaGraph& other) const {
  if (name_ != other.name_ || causes_.size() != other.causes_.size() ||
      modes_.size() != other.modes_.size() || effects_.size() != other.effects_.size() ||
      num_links() != other.num_links()) {
    return false;
  }
  auto same_nodes = [&](const std::vector<Vertex>& a, const std::vector<Vertex>& b) {
    for (std::size_t i = 0; i < a.size(); ++i) {
      const auto& x = graph_[a[i]];
      const auto& y = other.graph_[b[i]];
      if (x.id != y.id || x.label != y.label || x.kind != y.kind || x.severity != y.severity) {
        return false;
      }
    }
    return true;
  };
  if (!same_nodes(causes_, other.causes_) || !same_nodes(modes_, other.modes_) ||
      !same_nodes(effects_, other.effects_)) {
    return false;
  }
  for (auto e : boost::make_iterator_range(boost::edges(graph_))) {
    auto f = other.find(graph_[boost::source(e, graph_)].id);
    auto t = other.find(graph_[boost::target(e, graph_)].id);
    if (!f || !t) return false;
    auto p = other.link_p(*f, *t);
    if (!p || *p != graph_[e].p) return false;
    if (other.link_detection(*f, *t) != graph_[e].detection) return false;
  }
  return true;
}

}  // namespace fmea::semantics
