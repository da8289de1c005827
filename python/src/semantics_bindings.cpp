// fmeanet.Graph, fmeanet.Tables, inference, corruption, distances and events.
//
// Tables' arrays (w_cm, w_me, severity, the supports) are read-only NumPy views of the C++
// matrices, alive as long as the Tables object; Tables.replace() makes new, checked tables.
// Results (beliefs, posteriors, gradients) are NumPy arrays that own their data. Arguments are
// checked by the validators of validate.hpp, one per kind.
#include "bindings.hpp"
#include "validate.hpp"

#include "fmea/semantics/corruption.hpp"
#include "fmea/semantics/distance.hpp"
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/event_statistics.hpp"

#include <pybind11/eigen.h>
#include <pybind11/operators.h>
#include <pybind11/stl.h>

#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

namespace fmea::python {
namespace {

using namespace fmea::semantics;

// A NodeRef and the graph it belongs to, so that leads_to can refuse a node of another graph
// (whose vertex index would silently name, or create, a vertex of this one).
struct Node {
  FmeaGraph* graph;
  NodeRef ref;
};

// A read-only view of one of the Tables' Eigen members (a matrix, or the severity vector as 1-D),
// owned by the Python Tables object.
template <auto Member>
auto table_view() {
  return [](py::object self) {
    const auto& m = self.cast<const Tables&>().*Member;
    using M = std::decay_t<decltype(m)>;
    if constexpr (M::ColsAtCompileTime == 1) {
      return readonly_view(m.data(), {m.size()}, self);
    } else {
      return readonly_view(m.data(), {m.rows(), m.cols()}, self);
    }
  };
}

std::vector<std::string> ids_of(const FmeaGraph& g, const std::vector<Vertex>& nodes) {
  std::vector<std::string> ids;
  ids.reserve(nodes.size());
  for (Vertex v : nodes) ids.push_back(g.node(v).id);
  return ids;
}

void require_same_shape(const Tables& a, const Tables& b) {
  if (a.num_causes() != b.num_causes() || a.num_modes() != b.num_modes() ||
      a.num_effects() != b.num_effects()) {
    std::ostringstream o;
    o << "tables of different shapes: " << a.num_causes() << "x" << a.num_modes() << "x"
      << a.num_effects() << " and " << b.num_causes() << "x" << b.num_modes() << "x"
      << b.num_effects() << " (causes x modes x effects)";
    throw std::invalid_argument(o.str());
  }
}

// A new Tables with some arrays replaced (None: kept), checked.
Tables replace_tables(const Tables& t, const py::object& w_cm, const py::object& w_me,
                      const py::object& severity) {
  Tables r = t;
  if (!w_cm.is_none()) r.w_cm = table_array(w_cm, r.w_cm.rows(), r.w_cm.cols(), "w_cm");
  if (!w_me.is_none()) r.w_me = table_array(w_me, r.w_me.rows(), r.w_me.cols(), "w_me");
  if (!severity.is_none()) r.severity = table_array(severity, r.severity.size(), -1, "severity");
  const std::string problem = r.check();
  if (!problem.empty()) throw std::invalid_argument("tables: " + problem);
  return r;
}

// Events built in Python are checked against the schema before the C++ writers index with them
// (EventStatistics::check: cause, belief, mode, effect, confidence), with its message.
void check_events(const Tables& t, const std::vector<Event>& events) {
  const solvers::EventStatistics shape(t.schema);
  for (std::size_t i = 0; i < events.size(); ++i) {
    try {
      shape.check(events[i]);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("events[" + std::to_string(i) + "]: " + e.what());
    }
  }
}

DiagnosticModel diagnostic_model(double mode_accuracy, double effect_accuracy,
                                 double correct_confidence_low, double wrong_confidence_high,
                                 double mode_observed, double effect_observed) {
  DiagnosticModel d;
  d.mode_accuracy = mode_accuracy;
  d.effect_accuracy = effect_accuracy;
  d.correct_confidence_low = correct_confidence_low;
  d.wrong_confidence_high = wrong_confidence_high;
  d.mode_observed = mode_observed;
  d.effect_observed = effect_observed;
  std::string error;
  if (!d.is_valid(&error)) throw std::invalid_argument("diagnostic: " + error);
  return d;
}

}  // namespace

void register_semantics(py::module_& m) {
  py::class_<Node>(m, "Node", "A node of a graph under construction (Graph.cause/mode/effect).")
      .def_property_readonly("id", [](const Node& n) { return n.ref.id(); })
      .def(
          "leads_to",
          [](Node& self, const Node& to, double p) {
            if (to.graph != self.graph) {
              throw std::invalid_argument("leads_to: node '" + to.ref.id() +
                                          "' belongs to another graph than '" + self.ref.id() +
                                          "'");
            }
            self.ref.leads_to(to.ref, p);
            return self;
          },
          py::arg("to"), py::arg("p"), py::keep_alive<0, 1>(),
          "Adds the link self -> to with probability p; returns self, so calls chain.")
      .def("__repr__", [](const Node& n) { return "<fmeanet.Node '" + n.ref.id() + "'>"; });

  py::class_<FmeaGraph>(m, "Graph",
                        "A typed cause -> mode -> effect DAG (fmea::semantics::FmeaGraph).")
      .def(py::init<std::string>(), py::arg("name") = "")
      .def_static("load", &load_graph, py::arg("path"), "Reads and validates a JSON graph file.")
      .def_static("parse", &parse_graph, py::arg("text"), py::arg("source") = "<string>",
                  "Parses and validates JSON graph text; `source` names it in errors.")
      .def_static("preset", &load_preset, py::arg("name"))
      .def_static("load_or_preset", &load_graph_or_preset, py::arg("path_or_preset"))
      .def_static("from_tables", &graph_from_tables, py::arg("tables"))
      .def(
          "save", [](const FmeaGraph& g, const std::string& path) { save_graph(g, path); },
          py::arg("path"))
      .def("to_json", &graph_to_string, "Pretty-printed JSON text (docs/formats.md).")
      .def("to_dot", &FmeaGraph::to_dot)
      .def(
          "cause",
          [](FmeaGraph& g, std::string_view id, std::string_view label) {
            return Node{&g, g.cause(id, label)};
          },
          py::arg("id"), py::arg("label") = "", py::keep_alive<0, 1>())
      .def(
          "mode",
          [](FmeaGraph& g, std::string_view id, std::string_view label) {
            return Node{&g, g.mode(id, label)};
          },
          py::arg("id"), py::arg("label") = "", py::keep_alive<0, 1>())
      .def(
          "effect",
          [](FmeaGraph& g, std::string_view id, std::optional<double> severity,
             std::string_view label) {
            return Node{&g, severity ? g.effect(id, *severity, label) : g.effect(id)};
          },
          py::arg("id"), py::arg("severity") = py::none(), py::arg("label") = "",
          py::keep_alive<0, 1>(),
          "Get-or-create an effect; without a severity, the existing effect `id`.")
      .def(
          "link",
          [](FmeaGraph& g, std::string_view from, std::string_view to, double p) {
            g.link(from, to, p);
          },
          py::arg("from_id"), py::arg("to_id"), py::arg("p"))
      .def(
          "validate",
          [](const FmeaGraph& g, double tol) {
            g.validate(ValidateOptions{tolerance_argument(tol, "row_sum_tolerance")});
          },
          py::arg("row_sum_tolerance") = 1e-6,
          "Raises GraphError (a ValueError) listing every problem, one per line.")
      .def("normalize_rows", &FmeaGraph::normalize_rows)
      .def_property("name", &FmeaGraph::name, &FmeaGraph::set_name)
      .def_property("source", &FmeaGraph::source, &FmeaGraph::set_source)
      .def_property_readonly("num_links", &FmeaGraph::num_links)
      .def_property_readonly("cause_ids", [](const FmeaGraph& g) { return ids_of(g, g.causes()); })
      .def_property_readonly("mode_ids", [](const FmeaGraph& g) { return ids_of(g, g.modes()); })
      .def_property_readonly("effect_ids",
                             [](const FmeaGraph& g) { return ids_of(g, g.effects()); })
      .def(
          "link_p",
          [](const FmeaGraph& g, std::string_view from, std::string_view to) {
            const auto f = g.find(from);
            const auto t = g.find(to);
            if (!f) throw std::invalid_argument("unknown node '" + std::string(from) + "'");
            if (!t) throw std::invalid_argument("unknown node '" + std::string(to) + "'");
            return g.link_p(*f, *t);
          },
          py::arg("from_id"), py::arg("to_id"), "P(to | from), or None for a structural zero.")
      .def("tables", &tables_from_graph, "Dense tables of the validated graph (a copy).")
      .def(py::self == py::self)
      .def("__repr__", [](const FmeaGraph& g) {
        return "<fmeanet.Graph '" + g.name() + "': " + std::to_string(g.causes().size()) +
               " causes, " + std::to_string(g.modes().size()) + " modes, " +
               std::to_string(g.effects().size()) + " effects, " + std::to_string(g.num_links()) +
               " links>";
      });
  m.def("preset_names", &preset_names);

  py::class_<Tables>(m, "Tables",
                     "Dense tables w_cm (|C| x |M|), w_me (|M| x |E|), severity (|E|). The "
                     "arrays are read-only views of the C++ matrices (no copy).")
      .def(py::init(&tables_from_graph), py::arg("graph"))
      .def_property_readonly("w_cm", table_view<&Tables::w_cm>())
      .def_property_readonly("w_me", table_view<&Tables::w_me>())
      .def_property_readonly("severity", table_view<&Tables::severity>())
      .def_property_readonly("cm_support", table_view<&Tables::cm_support>())
      .def_property_readonly("me_support", table_view<&Tables::me_support>())
      .def_property_readonly("name", [](const Tables& t) { return t.schema.name; })
      .def_property_readonly("cause_ids", [](const Tables& t) { return t.schema.cause_ids; })
      .def_property_readonly("mode_ids", [](const Tables& t) { return t.schema.mode_ids; })
      .def_property_readonly("effect_ids", [](const Tables& t) { return t.schema.effect_ids; })
      .def_property_readonly("num_causes", &Tables::num_causes)
      .def_property_readonly("num_modes", &Tables::num_modes)
      .def_property_readonly("num_effects", &Tables::num_effects)
      .def("cause_severity", &Tables::cause_severity,
           "Expected severity of each cause, w_cm @ w_me @ severity (a new array).")
      .def(
          "check",
          [](const Tables& t, double tol) { return t.check(tolerance_argument(tol, "tol")); },
          py::arg("tol") = 1e-6, "'' if consistent, else what is wrong.")
      .def("uniform", &uniform_tables, "Same schema and support, rows uniform over the support.")
      .def("to_graph", &graph_from_tables)
      .def("replace", &replace_tables, py::arg("w_cm") = py::none(), py::arg("w_me") = py::none(),
           py::arg("severity") = py::none(),
           "New tables with the given arrays replaced (copied); ValueError unless they check.")
      .def(
          "to_text",
          [](const Tables& t, int precision) {
            return format_tables(t, precision_argument(precision, "precision"));
          },
          py::arg("precision") = 3)
      .def("__repr__", [](const Tables& t) {
        return "<fmeanet.Tables '" + t.schema.name + "': " + std::to_string(t.num_causes()) + "x" +
               std::to_string(t.num_modes()) + "x" + std::to_string(t.num_effects()) + ">";
      });
  py::implicitly_convertible<FmeaGraph, Tables>();

  // ---- Inference ----
  py::class_<Beliefs>(m, "Beliefs")
      .def_readonly("mode_belief", &Beliefs::mode_belief)
      .def_readonly("effect_belief", &Beliefs::effect_belief)
      .def_readonly("risk", &Beliefs::risk);
  m.def(
      "forward",
      [](const Tables& t, const py::object& cause_belief) {
        const Matrix b = belief_rows(cause_belief, t.num_causes(), "cause_belief");
        py::gil_scoped_release release;
        return forward(t, b);
      },
      py::arg("tables"), py::arg("cause_belief"),
      "Batched forward propagation, eq. (3)-(4): cause_belief (n, |C|) -> mode_belief (n, |M|), "
      "effect_belief (n, |E|), risk (n,).");

  py::class_<Posterior>(m, "Posterior")
      .def_readonly("ok", &Posterior::ok)
      .def_readonly("posterior", &Posterior::posterior)
      .def_readonly("evidence", &Posterior::evidence);
  m.def(
      "cause_given_mode",
      [](const Tables& t, const py::object& prior, const py::object& mode) {
        return cause_given_mode(t, probability_row(prior, t.num_causes(), "cause_prior"),
                                node_argument(mode, t.schema.mode_ids, "mode"));
      },
      py::arg("tables"), py::arg("cause_prior"), py::arg("mode"));
  m.def(
      "cause_given_effect",
      [](const Tables& t, const py::object& prior, const py::object& effect) {
        return cause_given_effect(t, probability_row(prior, t.num_causes(), "cause_prior"),
                                  node_argument(effect, t.schema.effect_ids, "effect"));
      },
      py::arg("tables"), py::arg("cause_prior"), py::arg("effect"));
  m.def(
      "mode_given_effect",
      [](const Tables& t, const py::object& prior, const py::object& effect) {
        return mode_given_effect(t, probability_row(prior, t.num_causes(), "cause_prior"),
                                 node_argument(effect, t.schema.effect_ids, "effect"));
      },
      py::arg("tables"), py::arg("cause_prior"), py::arg("effect"));

  py::class_<PathAttribution>(m, "PathAttribution")
      .def_readonly("cause", &PathAttribution::cause)
      .def_readonly("mode", &PathAttribution::mode)
      .def_readonly("effect", &PathAttribution::effect)
      .def_readonly("probability", &PathAttribution::probability)
      .def_readonly("contribution", &PathAttribution::contribution)
      .def_readonly("share", &PathAttribution::share);
  m.def(
      "attribute_risk",
      [](const Tables& t, const py::object& belief) {
        return attribute_risk(t, probability_row(belief, t.num_causes(), "cause_belief"));
      },
      py::arg("tables"), py::arg("cause_belief"),
      "Risk share of every cause -> mode -> effect path, largest contribution first.");
  m.def(
      "risk_gradient",
      [](const Tables& t, const py::object& belief) {
        RiskGradient g = risk_gradient(t, belief_rows(belief, t.num_causes(), "cause_belief"));
        return py::make_tuple(g.d_w_cm, g.d_w_me);
      },
      py::arg("tables"), py::arg("cause_belief"),
      "(d risk / d w_cm, d risk / d w_me) summed over the batch.");

  py::class_<FmeaRow>(m, "FmeaRow", "One row of the FMEA worksheet.")
      .def_readonly("cause", &FmeaRow::cause)
      .def_readonly("mode", &FmeaRow::mode)
      .def_readonly("effect", &FmeaRow::effect)
      .def_readonly("severity", &FmeaRow::severity)
      .def_readonly("occurrence", &FmeaRow::occurrence)
      .def_readonly("criticality", &FmeaRow::criticality);
  m.def(
      "fmea_ranking",
      [](const Tables& t, const py::object& prior) {
        if (prior.is_none()) return fmea_ranking(t);
        const Vector p = probability_row(prior, t.num_causes(), "cause_prior");
        return fmea_ranking(t, &p);
      },
      py::arg("tables"), py::arg("cause_prior") = py::none(),
      "The FMEA worksheet: every cause -> mode -> effect chain by criticality S x O.");
  m.def(
      "format_ranking",
      [](const Tables& t, const std::vector<FmeaRow>& rows, std::size_t limit) {
        ranking_rows(t, rows, "rows");
        return format_ranking(t, rows, limit);
      },
      py::arg("tables"), py::arg("rows"), py::arg("limit") = 20,
      "Aligned text of the top `limit` rows of fmea_ranking(tables).");

  // ---- Corruption and distances ----
  py::class_<ChangedEntry>(m, "ChangedEntry")
      .def_readonly("table", &ChangedEntry::table)
      .def_readonly("row", &ChangedEntry::row)
      .def_readonly("col", &ChangedEntry::col)
      .def_readonly("before", &ChangedEntry::before)
      .def_readonly("after", &ChangedEntry::after);
  py::class_<CorruptionResult>(m, "CorruptionResult")
      .def_readonly("tables", &CorruptionResult::tables)
      .def_readonly("changed", &CorruptionResult::changed)
      .def_readonly("description", &CorruptionResult::description);
  m.def(
      "corrupt",
      [](const Tables& t, const std::string& kind, std::uint64_t seed, int flip_rows,
         double severity_factor, int permute_count) {
        CorruptionOptions o;
        o.seed = seed;
        o.flip_rows = flip_rows;
        o.severity_factor = severity_factor;
        o.permute_count = permute_count;
        return corrupt(t, parse_corruption_kind(kind), o);
      },
      py::arg("tables"), py::arg("kind"), py::arg("seed") = 0, py::arg("flip_rows") = 3,
      py::arg("severity_factor") = 4.0, py::arg("permute_count") = 0,
      "Prior corruption: kind 'link-flip', 'severity', 'row-perm', 'col-perm' or 'joint'.");

  py::class_<RowDistances>(m, "RowDistances")
      .def_readonly("l1", &RowDistances::l1)
      .def_readonly("max_abs", &RowDistances::max_abs)
      .def_readonly("kl", &RowDistances::kl);
  py::class_<TableDistance>(m, "TableDistance")
      .def_readonly("cm", &TableDistance::cm)
      .def_readonly("me", &TableDistance::me)
      .def_readonly("severity_max_abs", &TableDistance::severity_max_abs)
      .def_readonly("max_abs", &TableDistance::max_abs)
      .def_readonly("total_kl", &TableDistance::total_kl);
  m.def(
      "distance",
      [](const Tables& a, const Tables& b) {
        require_same_shape(a, b);
        return distance(a, b);
      },
      py::arg("a"), py::arg("b"), "Row-wise L1, max and KL(a || b) of two table sets.");

  // ---- Events ----
  py::class_<Event>(m, "Event", "One diagnostic report; indices into the tables, -1 = absent.")
      .def(py::init([](int cause, int mode, int effect, double confidence, int episode, int t,
                       int agent, std::optional<Vector> cause_belief) {
             Event e;
             e.cause = cause;
             e.mode = mode;
             e.effect = effect;
             e.confidence = confidence;
             e.episode = episode;
             e.t = t;
             e.agent = agent;
             if (cause_belief) e.cause_belief = *cause_belief;
             return e;
           }),
           py::arg("cause") = -1, py::arg("mode") = -1, py::arg("effect") = -1,
           py::arg("confidence") = 1.0, py::arg("episode") = -1, py::arg("t") = -1,
           py::arg("agent") = -1, py::arg("cause_belief") = py::none())
      .def_readwrite("episode", &Event::episode)
      .def_readwrite("t", &Event::t)
      .def_readwrite("agent", &Event::agent)
      .def_readwrite("cause", &Event::cause)
      .def_readwrite("cause_belief", &Event::cause_belief)
      .def_readwrite("mode", &Event::mode)
      .def_readwrite("effect", &Event::effect)
      .def_readwrite("confirmed_mode", &Event::confirmed_mode)
      .def_readwrite("confirmed_effect", &Event::confirmed_effect)
      .def_readwrite("confidence", &Event::confidence)
      .def(py::self == py::self)
      .def("__repr__", [](const Event& e) {
        std::ostringstream o;
        o << "<fmeanet.Event cause=" << e.cause << " mode=" << e.mode << " effect=" << e.effect
          << " confidence=" << e.confidence << ">";
        return o.str();
      });
  m.def(
      "format_event",
      [](const Tables& t, const Event& e) {
        check_events(t, {e});
        return format_event(t.schema, e);
      },
      py::arg("tables"), py::arg("event"), "One JSONL line (docs/formats.md).");

  py::class_<EventLog>(m, "EventLog")
      .def_readonly("events", &EventLog::events)
      .def_readonly("lines_read", &EventLog::lines_read)
      .def_readonly("bad_lines", &EventLog::bad_lines)
      .def_readonly("bad_by_kind", &EventLog::bad_by_kind)
      .def_readonly("first_errors", &EventLog::first_errors);
  m.def(
      "load_event_log",
      [](const std::string& path, const Tables& t, bool skip_bad, double belief_tolerance) {
        EventLogOptions o;
        o.skip_bad = skip_bad;
        o.belief_tolerance = tolerance_argument(belief_tolerance, "belief_tolerance");
        return load_event_log(path, t.schema, o);
      },
      py::arg("path"), py::arg("tables"), py::arg("skip_bad") = false,
      py::arg("belief_tolerance") = 1e-6);
  m.def(
      "parse_event_log",
      [](const std::string& text, const Tables& t, bool skip_bad, double belief_tolerance,
         const std::string& source) {
        EventLogOptions o;
        o.skip_bad = skip_bad;
        o.belief_tolerance = tolerance_argument(belief_tolerance, "belief_tolerance");
        return parse_event_log(text, t.schema, o, source);
      },
      py::arg("text"), py::arg("tables"), py::arg("skip_bad") = false,
      py::arg("belief_tolerance") = 1e-6, py::arg("source") = "<string>");
  m.def(
      "save_event_log",
      [](const std::string& path, const Tables& t, const std::vector<Event>& events) {
        check_events(t, events);
        save_event_log(path, t.schema, events);
      },
      py::arg("path"), py::arg("tables"), py::arg("events"));
  m.def(
      "simulate_events",
      [](const Tables& truth, std::size_t n, std::uint64_t seed, double mode_accuracy,
         double effect_accuracy, double correct_confidence_low, double wrong_confidence_high,
         double mode_observed, double effect_observed, const py::object& weights,
         double audit_fraction) {
        DiagnosticModel d =
            diagnostic_model(mode_accuracy, effect_accuracy, correct_confidence_low,
                             wrong_confidence_high, mode_observed, effect_observed);
        d.audit_fraction = audit_fraction;
        std::string error;
        if (!d.is_valid(&error)) throw std::invalid_argument("diagnostic: " + error);
        const Vector w = weights.is_none()
                             ? Vector()
                             : weight_vector(weights, truth.num_causes(), "cause_weights");
        py::gil_scoped_release release;
        return simulate_events(truth, n, seed, d, w);
      },
      py::arg("truth"), py::arg("n"), py::arg("seed") = 1, py::arg("mode_accuracy") = 0.9,
      py::arg("effect_accuracy") = 0.9, py::arg("correct_confidence_low") = 0.5,
      py::arg("wrong_confidence_high") = 0.6, py::arg("mode_observed") = 1.0,
      py::arg("effect_observed") = 1.0, py::arg("cause_weights") = py::none(),
      py::arg("audit_fraction") = 0.05,
      "n events drawn from the true tables through the diagnostic model (as `fmeanet "
      "simulate-events`, whose defaults these are: 5% of the events audited, their true mode "
      "and effect in confirmed_mode / confirmed_effect).");
}

}  // namespace fmea::python
