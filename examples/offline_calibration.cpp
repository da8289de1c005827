// Offline calibration through the library API, as `fmeanet calibrate` does it:
//   1. simulate a robot's diagnostic log from the world's true tables (paper-true),
//   2. write it as JSONL and read it back (the format a real robot would log),
//   3. correct the mis-specified prior (paper-misspecified, Tables VII(a)/VIII(c)) with Ceres,
//      cross-check with NLopt, and print which links were corrected,
//   4. do the same online, 256 events at a time, as a training loop would.
//
//   offline_calibration [OUT_DIR]     (default: offline_calibration-out)
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/solvers/calibrator.hpp"
#include "fmea/solvers/diagnostic_noise.hpp"
#include "fmea/solvers/online_calibrator.hpp"
#include "fmea/solvers/report.hpp"

#include <cstdio>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

namespace semantics = fmea::semantics;
namespace solvers = fmea::solvers;

int main(int argc, char** argv) try {
  const std::string out = argc > 1 ? argv[1] : "offline_calibration-out";
  std::filesystem::create_directories(out);
  const semantics::Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const semantics::Tables prior =
      semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));

  // 1-2. A log of 20,000 diagnostic events, written and read back.
  const semantics::DiagnosticModel diagnostic;  // 90% accurate reports, confidence in [0, 1]
  const std::string log_path = out + "/events.jsonl";
  semantics::save_event_log(log_path, truth.schema,
                            semantics::simulate_events(truth, 20000, /*seed=*/1, diagnostic));
  const semantics::EventLog log = semantics::load_event_log(log_path, prior.schema);
  std::cout << "read " << log.events.size() << " events from " << log_path << "\n\n";

  // 3. Calibrate. The noise model is told how accurate the reports passing the gate are.
  solvers::CalibrationOptions options;  // Ceres, prior_strength 20, tau_conf 0.5
  const solvers::GatedAccuracy gated = solvers::gated_report_accuracy(
      diagnostic, prior.num_modes(), prior.num_effects(), options.gating.tau_conf);
  options.mode_accuracy = gated.mode_accuracy;
  options.effect_accuracy = gated.effect_accuracy;
  solvers::Calibrator calibrator(options);
  const solvers::CalibrationReport report = calibrator.calibrate(prior, log.events, &truth);
  if (!report.converged) {
    std::cerr << "calibration did not converge: " << report.termination << "\n";
    return 2;
  }
  std::cout << solvers::format_report(report) << "\n";

  solvers::CalibrationOptions nlopt = options;
  nlopt.backend = solvers::CalibrationBackend::kNlopt;
  const solvers::CalibrationReport cross = solvers::calibrate(prior, log.events, nlopt, &truth);
  std::printf("NLopt cross-check: objective %.9g vs Ceres %.9g, largest entry difference %.2g\n\n",
              cross.objective.total, report.objective.total,
              semantics::distance(cross.tables, report.tables).max_abs);

  semantics::FmeaGraph calibrated = semantics::graph_from_tables(report.tables);
  calibrated.set_name("paper-calibrated");
  semantics::save_graph(calibrated, out + "/calibrated.json");
  solvers::save_report(out + "/report.json", report, options);

  // 4. Online: a replay buffer of 50,000 events, one bounded update (max_step 0.02) per batch.
  solvers::OnlineCalibratorOptions online_options;
  online_options.calibration.mode_accuracy = gated.mode_accuracy;
  online_options.calibration.effect_accuracy = gated.effect_accuracy;
  solvers::OnlineCalibrator online(prior, online_options);
  online.set_reference(truth);
  const auto stream = semantics::simulate_events(truth, 256 * 60, /*seed=*/2, diagnostic);
  std::cout << "online, 256 events per update:\n";
  for (int k = 0; k < 60; ++k) {
    online.add(std::vector<semantics::Event>(stream.begin() + 256 * k, stream.begin() + 256 * (k + 1)));
    const solvers::CalibrationReport r = online.update();
    if (k % 10 == 9) {
      std::printf("  update %2d: %5zu events buffered, largest error vs truth %.3f, %.3f ms\n",
                  k + 1, online.size(), r.to_reference->max_abs, 1e3 * r.total_seconds);
    }
  }
  std::cout << "\nwrote " << out << "/calibrated.json and " << out << "/report.json\n";
  return 0;
} catch (const std::exception& e) {
  std::cerr << "offline_calibration: " << e.what() << "\n";
  return 1;
}
