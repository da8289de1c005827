// A CalibrationReport for people (format_report) and for files (report_to_json, save_report).
// The JSON layout is documented in docs/formats.md ("Calibration report").
#pragma once

#include "fmea/solvers/calibration_options.hpp"
#include "fmea/solvers/calibrator.hpp"

#include <nlohmann/json_fwd.hpp>

#include <string>

namespace fmea::solvers {

// "P(slip | slippery_terrain)" for w_cm entries, "P(delay | slip)" for w_me entries.
std::string entry_name(const semantics::Schema& schema, const EntryChange& entry);

// Why a calibration used no event at all (report.data.events_in_data == 0): "N events read, X
// below GATE, Y with neither mode nor effect, Z impossible under the prior's links", with the
// gate as the front end names it ("--tau-conf 0.5", "tau_conf 0.5"); empty when some event was
// used. Its optimum is then the prior itself, which a front end must not pass off as
// calibrated: `fmeanet calibrate` and the Python calibrate() refuse with this text.
std::string unused_events_reason(const CalibrationReport& report, std::size_t events_read,
                                 const std::string& gate);

// "mode 0.981 [0.975, 0.986] from 1000 audits (981 agreeing); effect 1.000 (assumed: no audit in
// the log)": the accuracies a calibration's noise model used and where they came from.
std::string format_accuracy(const DiagnosticAccuracy& accuracy);

// A readable summary: solver and convergence, events used, objective, and which links were
// corrected from what to what (with the reference value when there is one).
std::string format_report(const CalibrationReport& report);

// Everything in the report, with ids instead of indices. `options` are recorded as given.
nlohmann::json report_to_json(const CalibrationReport& report, const CalibrationOptions& options);

// report_to_json, pretty-printed, written atomically (std::runtime_error naming the file).
void save_report(const std::string& path, const CalibrationReport& report,
                 const CalibrationOptions& options);

}  // namespace fmea::solvers
