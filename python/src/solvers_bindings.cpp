// fmeanet.calibrate, fmeanet.OnlineCalibrator and the calibration report.
//
// Options are keyword arguments named as the fields of fmea::solvers::CalibrationOptions
// (gating.tau_conf and gating.weight_by_confidence as tau_conf and weight_by_confidence; the
// enums by their names, e.g. backend="nlopt"); they are checked by CalibrationOptions::is_valid
// when the Calibrator is made, so a bad value gets the C++ message. Events are a JSONL path, a
// list of dicts in the JSONL form (parsed by the C++ reader, "line" i + 1 being element i), a list
// of fmeanet.Event, or a dict of NumPy arrays of indices {"cause", "mode", "effect"[,
// "confidence", "episode", "t", "agent", "confirmed_mode", "confirmed_effect"]} with -1 for "not
// reported" (or "not audited").
//
// OnlineCalibrator is not thread-safe (as in C++): one call at a time (ExclusiveUse, bindings.hpp),
// a second thread's call while update() runs raises RuntimeError.
#include "bindings.hpp"
#include "validate.hpp"

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/diagnostic_noise.hpp"
#include "fmea/solvers/intervals.hpp"
#include "fmea/solvers/online_calibrator.hpp"
#include "fmea/solvers/report.hpp"

#include <pybind11/eigen.h>
#include <pybind11/stl.h>
#include <nlohmann/json.hpp>

#include <climits>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace fmea::python {
namespace {

using namespace fmea::semantics;
using namespace fmea::solvers;

const char* const kOptionNames =
    "prior_strength, lambda_kl, prior_floor, tau_conf, weight_by_confidence, mode_accuracy, "
    "effect_accuracy, accuracy_from_audits, noise_model, max_step, backend, nlopt_algorithm, "
    "coupled_solve, "
    "max_em_iterations, max_iterations, gradient_tolerance, function_tolerance, "
    "stationarity_tolerance, moved_threshold";

// The value of option `name` as a T. A bool is refused as a number and a number as a bool
// (prior_strength=True is a mistake, not 1.0); an int option takes integers only (2.5 would be
// truncated).
template <typename T>
T option_value(const std::string& name, const py::handle& value) {
  const bool is_bool = PyBool_Check(value.ptr()) ||
                       py::isinstance(value, py::module_::import("numpy").attr("bool_"));
  const char* expected = std::is_same_v<T, bool>     ? "a bool"
                         : std::is_same_v<T, int>    ? "an int"
                         : std::is_same_v<T, double> ? "a number"
                                                     : "a str";
  const std::string refused = "calibration option " + name + ": expected " + expected + ", got " +
                              value_text(value) + " (" + type_name(value) + ")";
  if constexpr (std::is_same_v<T, int>) {
    long long v = 0;
    try {
      v = integer_argument(value, name.c_str(), expected);
    } catch (const std::invalid_argument&) {
      throw std::invalid_argument(refused);
    }
    if (v < INT_MIN || v > INT_MAX) throw std::invalid_argument(refused);
    return static_cast<int>(v);
  } else {
    if (is_bool != std::is_same_v<T, bool>) throw std::invalid_argument(refused);
    try {
      return value.cast<T>();
    } catch (const py::cast_error&) {
      throw std::invalid_argument(refused);
    }
  }
}

// Sets the options named in `kwargs` on `o`; unknown names are errors listing the known ones.
// Values are checked later, all at once, by CalibrationOptions::is_valid.
// As the CLI's --accuracy: an accuracy given is used as given (the log's audits are not used to
// estimate it), unless accuracy_from_audits is given too.
void apply_options(CalibrationOptions& o, const py::dict& kwargs) {
  bool accuracy_given = false, from_audits_given = false;
  for (const auto& [key, value] : kwargs) {
    const auto name = key.cast<std::string>();
    if (name == "prior_strength") {
      o.prior_strength = option_value<double>(name, value);
    } else if (name == "lambda_kl") {
      o.lambda_kl =
          value.is_none() ? std::nullopt : std::optional<double>(option_value<double>(name, value));
    } else if (name == "prior_floor") {
      o.prior_floor = option_value<double>(name, value);
    } else if (name == "tau_conf") {
      o.gating.tau_conf = option_value<double>(name, value);
    } else if (name == "weight_by_confidence") {
      o.gating.weight_by_confidence = option_value<bool>(name, value);
    } else if (name == "mode_accuracy") {
      o.mode_accuracy = option_value<double>(name, value);
      accuracy_given = true;
    } else if (name == "effect_accuracy") {
      o.effect_accuracy = option_value<double>(name, value);
      accuracy_given = true;
    } else if (name == "accuracy_from_audits") {
      o.accuracy_from_audits = option_value<bool>(name, value);
      from_audits_given = true;
    } else if (name == "noise_model") {
      o.noise_model = parse_noise_model(option_value<std::string>(name, value));
    } else if (name == "max_step") {
      o.max_step = option_value<double>(name, value);
    } else if (name == "backend") {
      o.backend = parse_calibration_backend(option_value<std::string>(name, value));
    } else if (name == "nlopt_algorithm") {
      o.nlopt_algorithm = parse_nlopt_algorithm(option_value<std::string>(name, value));
    } else if (name == "coupled_solve") {
      o.coupled_solve = parse_coupled_solve(option_value<std::string>(name, value));
    } else if (name == "max_em_iterations") {
      o.max_em_iterations = option_value<int>(name, value);
    } else if (name == "max_iterations") {
      o.max_iterations = option_value<int>(name, value);
    } else if (name == "gradient_tolerance") {
      o.gradient_tolerance = option_value<double>(name, value);
    } else if (name == "function_tolerance") {
      o.function_tolerance = option_value<double>(name, value);
    } else if (name == "stationarity_tolerance") {
      o.stationarity_tolerance = option_value<double>(name, value);
    } else if (name == "moved_threshold") {
      o.moved_threshold = option_value<double>(name, value);
    } else {
      throw std::invalid_argument("unknown calibration option '" + name + "', expected one of " +
                                  kOptionNames);
    }
  }
  if (accuracy_given && !from_audits_given) o.accuracy_from_audits = false;
}

std::vector<Event> events_from_arrays(const py::dict& arrays) {
  for (const auto& [key, value] : arrays) {
    const auto k = key.cast<std::string>();
    if (k != "cause" && k != "mode" && k != "effect" && k != "confidence" && k != "episode" &&
        k != "t" && k != "agent" && k != "confirmed_mode" && k != "confirmed_effect") {
      throw std::invalid_argument("events: unknown array '" + k +
                                  "', expected cause, mode, effect, confidence, episode, t, "
                                  "agent, confirmed_mode, confirmed_effect");
    }
  }
  if (!arrays.contains("cause")) throw std::invalid_argument("events: no \"cause\" array");
  // The cause column sets the length n the others must have; index_column checks each value is
  // an index or -1 (the tables' ranges are checked by the calibrator, per event).
  const char* const names[] = {"cause", "mode",  "effect",         "episode",
                               "t",     "agent", "confirmed_mode", "confirmed_effect"};
  constexpr int kColumns = 8;
  py::array_t<long long> columns[kColumns];
  const long long* data[kColumns];  // nullptr: absent, every value -1
  py::ssize_t n = -1;
  for (int k = 0; k < kColumns; ++k) {
    data[k] = nullptr;
    if (!arrays.contains(names[k])) continue;
    columns[k] = index_column(arrays[names[k]], names[k], n);
    if (k == 0) n = columns[k].shape(0);
    data[k] = columns[k].data();
  }
  DoubleArray confidence;
  if (arrays.contains("confidence")) {
    confidence =
        number_array(arrays["confidence"], "events[\"confidence\"]",
                     "a 1-D array of the length of events[\"cause\"] (" + std::to_string(n) + ")");
    if (confidence.ndim() != 1 || confidence.shape(0) != n) {
      throw std::invalid_argument(
          "events[\"confidence\"]: expected a 1-D array of the length of "
          "events[\"cause\"] (" +
          std::to_string(n) + "), got shape " + shape_text(confidence));
    }
  }
  const double* conf = arrays.contains("confidence") ? confidence.data() : nullptr;
  // The arrays stay referenced above; building the events needs no Python.
  py::gil_scoped_release release;
  std::vector<Event> events(static_cast<std::size_t>(n));
  auto value = [&](int k, py::ssize_t i) -> int {
    return data[k] ? static_cast<int>(data[k][i]) : -1;
  };
  for (py::ssize_t i = 0; i < n; ++i) {
    Event& e = events[static_cast<std::size_t>(i)];
    e.cause = value(0, i);
    if (e.cause < 0) {
      throw std::invalid_argument("events[\"cause\"][" + std::to_string(i) +
                                  "] = -1, expected a cause index (for cause beliefs give a "
                                  "list of fmeanet.Event or of dicts)");
    }
    e.mode = value(1, i);
    e.effect = value(2, i);
    e.episode = value(3, i);
    e.t = value(4, i);
    e.agent = value(5, i);
    e.confirmed_mode = value(6, i);
    e.confirmed_effect = value(7, i);
    e.confidence = conf ? conf[i] : 1.0;
  }
  return events;
}

// The events of any accepted form, under the tables' schema.
std::vector<Event> events_argument(const py::object& events, const Schema& schema, bool skip_bad) {
  EventLogOptions log_options;
  log_options.skip_bad = skip_bad;
  if (py::isinstance<py::str>(events) || py::hasattr(events, "__fspath__")) {
    const auto path = py::str(py::module_::import("os").attr("fspath")(events)).cast<std::string>();
    return load_event_log(path, schema, log_options).events;
  }
  if (py::isinstance<py::dict>(events)) return events_from_arrays(events.cast<py::dict>());
  if (!py::isinstance<py::sequence>(events)) {
    throw std::invalid_argument(
        "events: expected a JSONL path, a list of dicts or fmeanet.Event, or a dict of index "
        "arrays, got " +
        value_text(events) + " (" + type_name(events) + ")");
  }
  const auto seq = events.cast<py::sequence>();
  std::vector<Event> out;
  out.reserve(seq.size());
  bool any_dict = false, any_event = false;
  for (const auto& item : seq) {
    if (py::isinstance<Event>(item)) {
      any_event = true;
    } else if (py::isinstance<py::dict>(item)) {
      any_dict = true;
    } else {
      throw std::invalid_argument("events: list elements must be dicts or fmeanet.Event, got " +
                                  value_text(item) + " (" + type_name(item) + ")");
    }
  }
  if (any_event && !any_dict) {
    for (const auto& item : seq) out.push_back(item.cast<Event>());
    return out;
  }
  if (any_event) throw std::invalid_argument("events: a list of dicts or of Events, not both");
  // Dicts: one JSONL line each, read by the C++ reader, so they get its checks and messages.
  std::string text;
  for (const auto& item : seq) {
    text += json_dumps(item);
    text += '\n';
  }
  return parse_event_log(text, schema, log_options, "<events>").events;
}

py::object report_json(const CalibrationReport& r, const CalibrationOptions& o) {
  return py::module_::import("json").attr("loads")(report_to_json(r, o).dump());
}

// An OnlineCalibrator and its one-call-at-a-time flag: every method holds a Use.
struct PyOnlineCalibrator {
  OnlineCalibrator calibrator;
  ExclusiveUse exclusive{"OnlineCalibrator"};

  PyOnlineCalibrator(Tables prior, const OnlineCalibratorOptions& options)
      : calibrator(std::move(prior), options) {}
};

}  // namespace

void register_solvers(py::module_& m) {
  py::class_<ObjectiveValue>(m, "ObjectiveValue")
      .def_readonly("total", &ObjectiveValue::total)
      .def_readonly("data", &ObjectiveValue::data)
      .def_readonly("anchor", &ObjectiveValue::anchor);
  py::class_<DataSummary>(m, "DataSummary")
      .def_readonly("prior_strength", &DataSummary::prior_strength)
      .def_readonly("data_weight", &DataSummary::data_weight)
      .def_readonly("events_in_data", &DataSummary::events_in_data)
      .def_readonly("events_impossible", &DataSummary::events_impossible);
  py::class_<EntryChange>(m, "EntryChange")
      .def_readonly("table", &EntryChange::table)
      .def_readonly("row", &EntryChange::row)
      .def_readonly("col", &EntryChange::col)
      .def_readonly("prior", &EntryChange::prior)
      .def_readonly("calibrated", &EntryChange::calibrated)
      .def_readonly("reference", &EntryChange::reference);

  // dynamic_attr: calibrate() and update() attach .json, the report as `--report` writes it.
  py::class_<CalibrationReport>(m, "CalibrationReport", py::dynamic_attr())
      .def_readonly("tables", &CalibrationReport::tables)
      .def_readonly("backend", &CalibrationReport::backend)
      .def_readonly("converged", &CalibrationReport::converged)
      .def_readonly("termination", &CalibrationReport::termination)
      .def_readonly("iterations", &CalibrationReport::iterations)
      .def_readonly("evaluations", &CalibrationReport::evaluations)
      .def_readonly("blocks", &CalibrationReport::blocks)
      .def_readonly("coupled_blocks", &CalibrationReport::coupled_blocks)
      .def_readonly("kkt_residual", &CalibrationReport::kkt_residual)
      .def_readonly("solve_seconds", &CalibrationReport::solve_seconds)
      .def_readonly("total_seconds", &CalibrationReport::total_seconds)
      .def_readonly("objective", &CalibrationReport::objective)
      .def_readonly("start_objective", &CalibrationReport::start_objective)
      .def_readonly("data", &CalibrationReport::data)
      .def_readonly("events", &CalibrationReport::events)
      .def_readonly("events_gated_out", &CalibrationReport::events_gated_out)
      .def_readonly("events_uninformative", &CalibrationReport::events_uninformative)
      .def_readonly("belief_events", &CalibrationReport::belief_events)
      .def_readonly("step_limited_rows", &CalibrationReport::step_limited_rows)
      .def_readonly("max_change_from_start", &CalibrationReport::max_change_from_start)
      .def_readonly("change_cm", &CalibrationReport::change_cm)
      .def_readonly("change_me", &CalibrationReport::change_me)
      .def_readonly("moved", &CalibrationReport::moved)
      .def_readonly("max_abs_change", &CalibrationReport::max_abs_change)
      .def_readonly("to_prior", &CalibrationReport::to_prior)
      .def_readonly("prior_to_reference", &CalibrationReport::prior_to_reference)
      .def_readonly("to_reference", &CalibrationReport::to_reference)
      .def("__str__", &format_report);

  m.def(
      "calibrate",
      [](const Tables& prior, const py::object& events, std::optional<Tables> reference,
         bool skip_bad, std::optional<double> intervals, const py::kwargs& kwargs) {
        CalibrationOptions options;
        apply_options(options, kwargs);
        const std::vector<Event> ev = events_argument(events, prior.schema, skip_bad);
        CalibrationReport report;
        std::optional<EntryIntervals> entry_intervals;
        {
          py::gil_scoped_release release;
          Calibrator calibrator(options);
          report = calibrator.calibrate(prior, ev, reference ? &*reference : nullptr);
          // As `calibrate --intervals LEVEL`: only at a converged optimum.
          if (intervals && report.converged && report.data.events_in_data > 0) {
            entry_intervals = calibration_intervals(
                report.tables, prior, aggregate(ev, prior.schema, options.gating), options,
                *intervals, &report.accuracy);
          }
        }
        // As `fmeanet calibrate`: with no event in the data term the result is the prior.
        std::ostringstream gate;
        gate << "tau_conf " << options.gating.tau_conf;
        if (const std::string why = unused_events_reason(report, ev.size(), gate.str());
            !why.empty()) {
          throw py::value_error("calibrate: no usable event: " + why +
                                "; the result would be the prior unchanged (lower tau_conf or "
                                "give events)");
        }
        FmeaGraph graph = graph_from_tables(report.tables);
        graph.set_name(prior.schema.name.empty() ? "calibrated"
                                                 : prior.schema.name + "-calibrated");
        py::object json = report_json(report, options);
        py::object interval_json = py::none();
        if (entry_intervals) {
          interval_json = py::module_::import("json").attr("loads")(
              intervals_to_json(*entry_intervals, prior, report.tables).dump());
          json["intervals"] = interval_json;
        } else if (intervals) {
          throw py::value_error("calibrate: no intervals: the calibration did not converge (" +
                                report.termination + ")");
        }
        py::object r = py::cast(std::move(report));
        r.attr("json") = json;
        r.attr("intervals") = interval_json;
        return py::make_tuple(std::move(graph), r);
      },
      py::arg("prior"), py::arg("events"), py::arg("reference") = py::none(),
      py::arg("skip_bad") = false, py::arg("intervals") = py::none(),
      "calibrate(prior, events, reference=None, skip_bad=False, intervals=None, **options) -> "
      "(graph, report).\n"
      "Offline calibration (eq. (5)) of `prior` (Graph or Tables) on `events`; the graph is the "
      "calibrated tables (named '<prior>-calibrated', as `fmeanet calibrate` writes it), the "
      "report a CalibrationReport whose .json is the `--report` JSON. With intervals=LEVEL "
      "(e.g. 0.95), report.intervals (and report.json['intervals']) is the `--intervals LEVEL` "
      "object: per-table lower/upper/sd and the entries whose prior lies outside.");

  m.def(
      "gated_accuracy",
      [](const Tables& tables, double mode_accuracy, double effect_accuracy,
         double correct_confidence_low, double wrong_confidence_high, double tau_conf) {
        DiagnosticModel d;
        d.mode_accuracy = mode_accuracy;
        d.effect_accuracy = effect_accuracy;
        d.correct_confidence_low = correct_confidence_low;
        d.wrong_confidence_high = wrong_confidence_high;
        const GatedAccuracy a =
            gated_report_accuracy(d, tables.num_modes(), tables.num_effects(), tau_conf);
        return py::make_tuple(a.mode_accuracy, a.effect_accuracy, a.pass_rate);
      },
      py::arg("tables"), py::arg("mode_accuracy") = 0.9, py::arg("effect_accuracy") = 0.9,
      py::arg("correct_confidence_low") = 0.5, py::arg("wrong_confidence_high") = 0.6,
      py::arg("tau_conf") = 0.5,
      "gated_accuracy(tables, mode_accuracy=0.9, ...) -> (mode, effect, pass_rate): the "
      "accuracy of the reports of simulate_events' diagnostic that pass the confidence gate "
      "(what `fmeanet simulate-events` prints; the values to give calibrate's mode_accuracy and "
      "effect_accuracy for such a log).");

  using Use = ExclusiveUse::Use;
  using Self = PyOnlineCalibrator;
  py::class_<Self>(m, "OnlineCalibrator",
                   "Calibration inside a training loop: a replay buffer of events and bounded, "
                   "warm-started updates. Not thread-safe: one call at a time; a call while "
                   "another thread's call runs raises RuntimeError.")
      .def(py::init([](const Tables& prior, std::size_t buffer_capacity, const py::kwargs& kw) {
             OnlineCalibratorOptions o;
             o.buffer_capacity = buffer_capacity;
             apply_options(o.calibration, kw);
             return std::make_unique<Self>(prior, o);
           }),
           py::arg("prior"), py::arg("buffer_capacity") = 50000,
           "OnlineCalibrator(prior, buffer_capacity=50000, **options); options override the "
           "online defaults (max_step 0.02, coupled_solve 'em').")
      .def(
          "add",
          [](Self& s, const py::object& events) {
            const Use use(s.exclusive, "OnlineCalibrator.add");
            s.calibrator.add(events_argument(events, s.calibrator.prior().schema, false));
          },
          py::arg("events"))
      .def(
          "update",
          [](Self& s) {
            const Use use(s.exclusive, "OnlineCalibrator.update");
            CalibrationReport report;
            {
              py::gil_scoped_release release;
              report = s.calibrator.update();
            }
            py::object json = report_json(report, s.calibrator.options().calibration);
            py::object r = py::cast(std::move(report));
            r.attr("json") = json;
            return r;
          },
          "One bounded update on the buffer; the GIL is released while it runs.")
      // Copies: a view of the C++ tables would change under the caller at the next update.
      .def_property_readonly("tables",
                             [](Self& s) {
                               const Use use(s.exclusive, "OnlineCalibrator.tables");
                               return s.calibrator.tables();
                             })
      .def_property_readonly("prior",
                             [](Self& s) {
                               const Use use(s.exclusive, "OnlineCalibrator.prior");
                               return s.calibrator.prior();
                             })
      .def(
          "set_tables",
          [](Self& s, const Tables& t) {
            const Use use(s.exclusive, "OnlineCalibrator.set_tables");
            s.calibrator.set_tables(t);
          },
          py::arg("tables"))
      .def(
          "set_reference",
          [](Self& s, const Tables& t) {
            const Use use(s.exclusive, "OnlineCalibrator.set_reference");
            s.calibrator.set_reference(t);
          },
          py::arg("reference"))
      .def_property_readonly("size",
                             [](Self& s) {
                               const Use use(s.exclusive, "OnlineCalibrator.size");
                               return s.calibrator.size();
                             })
      .def_property_readonly("capacity",
                             [](Self& s) {
                               const Use use(s.exclusive, "OnlineCalibrator.capacity");
                               return s.calibrator.capacity();
                             })
      .def_property_readonly("total_added",
                             [](Self& s) {
                               const Use use(s.exclusive, "OnlineCalibrator.total_added");
                               return s.calibrator.total_added();
                             })
      .def("buffered_events",
           [](Self& s) {
             const Use use(s.exclusive, "OnlineCalibrator.buffered_events");
             return s.calibrator.buffered_events();
           })
      .def("clear",
           [](Self& s) {
             const Use use(s.exclusive, "OnlineCalibrator.clear");
             s.calibrator.clear();
           })
      .def("__len__", [](Self& s) {
        const Use use(s.exclusive, "OnlineCalibrator.__len__");
        return s.calibrator.size();
      });
}

}  // namespace fmea::python
