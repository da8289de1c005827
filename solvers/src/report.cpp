#include "fmea/solvers/report.hpp"

#include "fmea/semantics/json_io.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace fmea::solvers {
namespace {

using nlohmann::json;
using semantics::Matrix;
using semantics::Schema;

const std::string& row_id(const Schema& s, const EntryChange& e) {
  return e.table == "w_cm" ? s.cause_ids[e.row] : s.mode_ids[e.row];
}
const std::string& col_id(const Schema& s, const EntryChange& e) {
  return e.table == "w_cm" ? s.mode_ids[e.col] : s.effect_ids[e.col];
}

json matrix_json(const Matrix& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

json per_row(const semantics::Vector& v, const std::vector<std::string>& ids) {
  json o = json::object();
  for (Eigen::Index i = 0; i < v.size(); ++i) o[ids[i]] = v[i];  // inf becomes null
  return o;
}

json distance_json(const semantics::TableDistance& d, const Schema& s) {
  return {{"max_abs", d.max_abs},
          {"total_kl", d.total_kl},
          {"w_cm_max_abs", per_row(d.cm.max_abs, s.cause_ids)},
          {"w_me_max_abs", per_row(d.me.max_abs, s.mode_ids)},
          {"w_cm_l1", per_row(d.cm.l1, s.cause_ids)},
          {"w_me_l1", per_row(d.me.l1, s.mode_ids)}};
}

// Largest |change| over supported entries that are not in report.moved.
double largest_other_change(const CalibrationReport& r) {
  double largest = 0.0;
  auto scan = [&](const Matrix& change, const semantics::Support& support, const char* table) {
    for (Eigen::Index i = 0; i < change.rows(); ++i) {
      for (Eigen::Index j = 0; j < change.cols(); ++j) {
        if (!support(i, j)) continue;
        const bool moved = std::any_of(r.moved.begin(), r.moved.end(), [&](const EntryChange& e) {
          return e.table == table && e.row == i && e.col == j;
        });
        if (!moved) largest = std::max(largest, std::abs(change(i, j)));
      }
    }
  };
  scan(r.change_cm, r.tables.cm_support, "w_cm");
  scan(r.change_me, r.tables.me_support, "w_me");
  return largest;
}

}  // namespace

std::string entry_name(const Schema& schema, const EntryChange& e) {
  return "P(" + col_id(schema, e) + " | " + row_id(schema, e) + ")";
}

std::string unused_events_reason(const CalibrationReport& report, std::size_t events_read,
                                 const std::string& gate) {
  if (report.data.events_in_data > 0) return "";
  std::ostringstream o;
  o << events_read << " events read";
  if (report.events_gated_out > 0) {
    o << ", " << report.events_gated_out << " below " << gate;
  }
  if (report.events_uninformative > 0) {
    o << ", " << report.events_uninformative << " with neither mode nor effect";
  }
  if (report.data.events_impossible > 0) {
    o << ", " << report.data.events_impossible << " impossible under the prior's links";
  }
  return o.str();
}

namespace {

json accuracy_json(const AccuracyEstimate& a) {
  return {{"source", a.estimated ? "audits" : a.given ? "given" : "assumed"},
          {"value", a.value},
          {"sd", a.sd},
          {"lower", a.lower},
          {"upper", a.upper},
          {"audited", a.audited},
          {"agreeing", a.agreeing}};
}

// "mode 0.981 [0.975, 0.986] from 1000 audits (981 agreeing)", "mode 0.900 (given)" or
// "mode 1.000 (assumed: no audit in the log)".
std::string accuracy_text(const char* kind, const AccuracyEstimate& a) {
  std::ostringstream o;
  o << kind << " " << std::fixed << std::setprecision(3) << a.value;
  if (a.estimated) {
    o << " [" << a.lower << ", " << a.upper << "] from " << a.audited << " audits (" << a.agreeing
      << " agreeing)";
  } else {
    o << (a.given ? " (given)" : " (assumed: no audit in the log)");
  }
  return o.str();
}

}  // namespace

std::string format_accuracy(const DiagnosticAccuracy& accuracy) {
  return accuracy_text("mode", accuracy.mode) + "; " + accuracy_text("effect", accuracy.effect);
}

std::string format_report(const CalibrationReport& r) {
  const Schema& s = r.tables.schema;
  std::ostringstream o;
  o << std::setprecision(4);
  o << "solver " << r.backend << ": " << r.termination << "; " << r.iterations
    << " iterations, " << std::fixed << std::setprecision(2) << 1e3 * r.solve_seconds
    << " ms\n" << std::defaultfloat << std::setprecision(6);
  o << "events: " << r.events << " given, " << r.data.events_in_data << " in the fit, "
    << r.events_gated_out << " below the confidence gate, " << r.events_uninformative
    << " reporting nothing";
  if (r.data.events_impossible > 0) {
    o << ", " << r.data.events_impossible << " impossible under the graph's links (left out)";
  }
  if (r.belief_events > 0) o << "; " << r.belief_events << " with a cause belief";
  o << "\n";
  o << "diagnostic accuracy: " << format_accuracy(r.accuracy) << "\n";
  o << "objective " << r.objective.total << " (data " << r.objective.data << " + anchor "
    << r.objective.anchor << ", prior strength " << r.data.prior_strength
    << " pseudo-events per row), from " << r.start_objective.total << "\n";
  if (r.step_limited_rows > 0) {
    o << "step bound: " << r.step_limited_rows << " row" << (r.step_limited_rows == 1 ? "" : "s")
      << " stopped at the max step (largest change from the start " << r.max_change_from_start
      << ")\n";
  }
  std::size_t width = 0;
  for (const auto& e : r.moved) width = std::max(width, entry_name(s, e).size());
  o << std::fixed << std::setprecision(3);
  if (r.moved.empty()) {
    o << "no link moved more than the report threshold (largest change " << r.max_abs_change
      << ")\n";
  } else {
    o << "corrected links (" << r.moved.size() << "):\n";
    for (const auto& e : r.moved) {
      o << "  " << std::left << std::setw(static_cast<int>(width)) << entry_name(s, e)
        << std::right << "  " << e.prior << " -> " << e.calibrated;
      if (!std::isnan(e.reference)) o << "   (reference " << e.reference << ")";
      o << "\n";
    }
    o << "every other link moved at most " << largest_other_change(r) << "\n";
  }
  o << "KL(calibrated || prior) over rows: " << std::setprecision(4) << r.to_prior.total_kl
    << "\n";
  if (r.prior_to_reference && r.to_reference) {
    o << "distance to the reference, largest entry error: prior " << std::setprecision(3)
      << r.prior_to_reference->max_abs << " -> calibrated " << r.to_reference->max_abs
      << "; KL over rows: " << std::setprecision(4) << r.prior_to_reference->total_kl << " -> "
      << r.to_reference->total_kl << "\n";
  }
  return o.str();
}

json report_to_json(const CalibrationReport& r, const CalibrationOptions& options) {
  const Schema& s = r.tables.schema;
  json moved = json::array();
  for (const auto& e : r.moved) {
    json m = {{"table", e.table},         {"from", row_id(s, e)},
              {"to", col_id(s, e)},       {"prior", e.prior},
              {"calibrated", e.calibrated}, {"change", e.calibrated - e.prior}};
    if (!std::isnan(e.reference)) m["reference"] = e.reference;
    moved.push_back(std::move(m));
  }
  json opts = {
      {"backend", std::string(to_string(options.backend))},
      {"nlopt_algorithm", std::string(to_string(options.nlopt_algorithm))},
      {"prior_strength", options.prior_strength},
      {"lambda_kl", options.lambda_kl ? json(*options.lambda_kl) : json(nullptr)},
      {"prior_floor", options.prior_floor},
      {"tau_conf", options.gating.tau_conf},
      {"weight_by_confidence", options.gating.weight_by_confidence},
      {"mode_accuracy", options.mode_accuracy},
      {"effect_accuracy", options.effect_accuracy},
      {"noise_model", std::string(to_string(options.noise_model))},
      {"accuracy_from_audits", options.accuracy_from_audits},
      {"max_step", options.max_step},
      {"coupled_solve", std::string(to_string(options.coupled_solve))},
      {"max_em_iterations", options.max_em_iterations},
      {"max_iterations", options.max_iterations},
      {"stationarity_tolerance", options.stationarity_tolerance},
      {"gradient_tolerance", options.gradient_tolerance},
      {"function_tolerance", options.function_tolerance},
      {"moved_threshold", options.moved_threshold}};
  json j = {
      {"format", "fmeanet-calibration-report"},
      {"version", 1},
      {"graph", s.name},
      {"solver",
       {{"backend", r.backend},
        {"converged", r.converged},
        {"termination", r.termination},
        {"iterations", r.iterations},
        {"evaluations", r.evaluations},
        {"blocks", r.blocks},
        {"coupled_blocks", r.coupled_blocks},
        {"kkt_residual", r.kkt_residual},
        {"solve_seconds", r.solve_seconds},
        {"total_seconds", r.total_seconds}}},
      {"options", opts},
      {"events",
       {{"given", r.events},
        {"gated_out", r.events_gated_out},
        {"uninformative", r.events_uninformative},
        {"in_data", r.data.events_in_data},
        {"impossible", r.data.events_impossible},
        {"with_belief", r.belief_events},
        {"data_weight", r.data.data_weight}}},
      {"accuracy", {{"mode", accuracy_json(r.accuracy.mode)},
                    {"effect", accuracy_json(r.accuracy.effect)}}},
      {"objective",
       {{"total", r.objective.total},
        {"data", r.objective.data},
        {"anchor", r.objective.anchor},
        {"start_total", r.start_objective.total},
        {"prior_strength", r.data.prior_strength}}},
      {"step",
       {{"limited_rows", r.step_limited_rows},
        {"max_change_from_start", r.max_change_from_start}}},
      {"moved", std::move(moved)},
      {"max_abs_change", r.max_abs_change},
      {"kl_to_prior",
       {{"total", r.to_prior.total_kl},
        {"w_cm", per_row(r.to_prior.cm.kl, s.cause_ids)},
        {"w_me", per_row(r.to_prior.me.kl, s.mode_ids)}}},
      {"tables",
       {{"causes", s.cause_ids},
        {"modes", s.mode_ids},
        {"effects", s.effect_ids},
        {"w_cm", matrix_json(r.tables.w_cm)},
        {"w_me", matrix_json(r.tables.w_me)},
        {"change_w_cm", matrix_json(r.change_cm)},
        {"change_w_me", matrix_json(r.change_me)}}}};
  if (r.prior_to_reference && r.to_reference) {
    j["reference"] = {{"prior", distance_json(*r.prior_to_reference, s)},
                      {"calibrated", distance_json(*r.to_reference, s)}};
  }
  return j;
}

void save_report(const std::string& path, const CalibrationReport& report,
                 const CalibrationOptions& options) {
  semantics::write_file_atomic(path, report_to_json(report, options).dump(2) + "\n");
}

}  // namespace fmea::solvers
