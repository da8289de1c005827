#include "fmea/semantics/tables.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace fmea::semantics {
namespace {

std::optional<int> index_of(const std::vector<std::string>& ids, const std::string& id) {
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == id) return static_cast<int>(i);
  }
  return std::nullopt;
}

}  // namespace

std::optional<int> Schema::cause_index(const std::string& id) const {
  return index_of(cause_ids, id);
}
std::optional<int> Schema::mode_index(const std::string& id) const {
  return index_of(mode_ids, id);
}
std::optional<int> Schema::effect_index(const std::string& id) const {
  return index_of(effect_ids, id);
}

Vector Tables::cause_severity() const { return w_cm * (w_me * severity); }

std::string Tables::check(double tol) const {
  if (std::string error; !is_valid_tolerance(tol, "tol", &error)) return error;
  std::ostringstream err;
  const auto c = schema.cause_ids.size(), m = schema.mode_ids.size(),
             e = schema.effect_ids.size();
  if (static_cast<std::size_t>(w_cm.rows()) != c || static_cast<std::size_t>(w_cm.cols()) != m) {
    err << "w_cm is " << w_cm.rows() << "x" << w_cm.cols() << ", expected " << c << "x" << m;
    return err.str();
  }
  if (static_cast<std::size_t>(w_me.rows()) != m || static_cast<std::size_t>(w_me.cols()) != e) {
    err << "w_me is " << w_me.rows() << "x" << w_me.cols() << ", expected " << m << "x" << e;
    return err.str();
  }
  if (static_cast<std::size_t>(severity.size()) != e) {
    err << "severity has " << severity.size() << " entries, expected " << e;
    return err.str();
  }
  if (cm_support.rows() != w_cm.rows() || cm_support.cols() != w_cm.cols() ||
      me_support.rows() != w_me.rows() || me_support.cols() != w_me.cols()) {
    return "support masks do not match the table shapes";
  }
  auto check_table = [&](const Matrix& w, const Support& s, const char* name,
                         const std::vector<std::string>& rows,
                         const std::vector<std::string>& cols) -> std::string {
    for (Eigen::Index r = 0; r < w.rows(); ++r) {
      for (Eigen::Index k = 0; k < w.cols(); ++k) {
        const double x = w(r, k);
        if (!std::isfinite(x) || x < 0.0) {
          std::ostringstream o;
          o << name << "[" << rows[r] << ", " << cols[k] << "] = " << x << " is not >= 0";
          return o.str();
        }
        if (!s(r, k) && x != 0.0) {
          std::ostringstream o;
          o << name << "[" << rows[r] << ", " << cols[k] << "] = " << x
            << " is outside the support (a structural zero)";
          return o.str();
        }
      }
      const double sum = w.row(r).sum();
      if (!(std::abs(sum - 1.0) <= tol)) {
        std::ostringstream o;
        o << name << " row " << rows[r] << " sums to " << sum << ", expected 1";
        return o.str();
      }
    }
    return "";
  };
  if (auto s = check_table(w_cm, cm_support, "w_cm", schema.cause_ids, schema.mode_ids);
      !s.empty()) {
    return s;
  }
  if (auto s = check_table(w_me, me_support, "w_me", schema.mode_ids, schema.effect_ids);
      !s.empty()) {
    return s;
  }
  for (Eigen::Index k = 0; k < severity.size(); ++k) {
    if (!std::isfinite(severity[k]) || severity[k] < 0.0) {
      err << "severity of " << schema.effect_ids[k] << " = " << severity[k] << " is not >= 0";
      return err.str();
    }
  }
  return "";
}

Tables tables_from_graph(const FmeaGraph& graph) {
  graph.validate();
  Tables t;
  t.schema.name = graph.name();
  for (Vertex v : graph.causes()) {
    t.schema.cause_ids.push_back(graph.node(v).id);
    t.schema.cause_labels.push_back(graph.node(v).label);
  }
  for (Vertex v : graph.modes()) {
    t.schema.mode_ids.push_back(graph.node(v).id);
    t.schema.mode_labels.push_back(graph.node(v).label);
  }
  for (Vertex v : graph.effects()) {
    t.schema.effect_ids.push_back(graph.node(v).id);
    t.schema.effect_labels.push_back(graph.node(v).label);
  }
  const auto nc = static_cast<Eigen::Index>(graph.causes().size());
  const auto nm = static_cast<Eigen::Index>(graph.modes().size());
  const auto ne = static_cast<Eigen::Index>(graph.effects().size());
  // Refuse before allocating: a sparse 10k x 10k x 10k graph would need gigabytes.
  const double entries = static_cast<double>(nc) * static_cast<double>(nm) +
                         static_cast<double>(nm) * static_cast<double>(ne);
  if (entries > static_cast<double>(kMaxDenseTableEntries)) {
    std::ostringstream o;
    o << (graph.source().empty() ? std::string("graph") : graph.source()) << ": dense tables of "
      << nc << "x" << nm << " + " << nm << "x" << ne << " = " << entries
      << " entries would need " << std::fixed << std::setprecision(1)
      << entries * (sizeof(double) + sizeof(bool)) / (1024.0 * 1024.0 * 1024.0)
      << " GiB, more than the limit of " << kMaxDenseTableEntries
      << " entries (this command works on dense tables; the graph has " << graph.num_links()
      << " links)";
    throw GraphError({o.str()});
  }
  t.w_cm = Matrix::Zero(nc, nm);
  t.w_me = Matrix::Zero(nm, ne);
  t.cm_support = Support::Constant(nc, nm, false);
  t.me_support = Support::Constant(nm, ne, false);
  t.severity.resize(ne);
  // Column of each vertex within its kind; then one pass over the links.
  const BoostGraph& bg = graph.boost_graph();
  std::vector<Eigen::Index> column(boost::num_vertices(bg), 0);
  for (Eigen::Index m = 0; m < nm; ++m) column[graph.modes()[m]] = m;
  for (Eigen::Index e = 0; e < ne; ++e) column[graph.effects()[e]] = e;
  for (Eigen::Index c = 0; c < nc; ++c) {
    for (auto edge : boost::make_iterator_range(boost::out_edges(graph.causes()[c], bg))) {
      const Eigen::Index m = column[boost::target(edge, bg)];
      t.w_cm(c, m) = bg[edge].p;
      t.cm_support(c, m) = true;
    }
  }
  for (Eigen::Index m = 0; m < nm; ++m) {
    for (auto edge : boost::make_iterator_range(boost::out_edges(graph.modes()[m], bg))) {
      const Eigen::Index e = column[boost::target(edge, bg)];
      t.w_me(m, e) = bg[edge].p;
      t.me_support(m, e) = true;
    }
  }
  for (Eigen::Index e = 0; e < ne; ++e) t.severity[e] = graph.node(graph.effects()[e]).severity;
  return t;
}

FmeaGraph graph_from_tables(const Tables& tables) {
  FmeaGraph g(tables.schema.name);
  const auto& s = tables.schema;
  std::vector<NodeRef> causes, modes, effects;
  for (int c = 0; c < s.num_causes(); ++c) causes.push_back(g.cause(s.cause_ids[c], s.cause_labels[c]));
  for (int m = 0; m < s.num_modes(); ++m) modes.push_back(g.mode(s.mode_ids[m], s.mode_labels[m]));
  for (int e = 0; e < s.num_effects(); ++e) {
    effects.push_back(g.effect(s.effect_ids[e], tables.severity[e], s.effect_labels[e]));
  }
  for (int c = 0; c < s.num_causes(); ++c) {
    for (int m = 0; m < s.num_modes(); ++m) {
      if (tables.cm_support(c, m)) causes[c].leads_to(modes[m], tables.w_cm(c, m));
    }
  }
  for (int m = 0; m < s.num_modes(); ++m) {
    for (int e = 0; e < s.num_effects(); ++e) {
      if (tables.me_support(m, e)) modes[m].leads_to(effects[e], tables.w_me(m, e));
    }
  }
  return g;
}

Tables uniform_tables(const Tables& like) {
  Tables t = like;
  auto fill = [](Matrix& w, const Support& s) {
    for (Eigen::Index r = 0; r < w.rows(); ++r) {
      const double n = static_cast<double>(s.row(r).count());
      for (Eigen::Index k = 0; k < w.cols(); ++k) w(r, k) = s(r, k) ? 1.0 / n : 0.0;
    }
  };
  fill(t.w_cm, t.cm_support);
  fill(t.w_me, t.me_support);
  return t;
}

}  // namespace fmea::semantics
