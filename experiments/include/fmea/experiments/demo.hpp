// The main job of `make demo`: FMEA-Net against Static-FMEA under prior mismatch.
//
//   1. semantics   the world's true tables and the expert's mis-specified prior side by side,
//                  where the prior is wrong, a diagnosis, the FMEA worksheet
//   2. calibration 20,000 diagnostic events simulated from the truth; offline calibration of the
//                  prior (Ceres): which links it corrected, from what to what
//   3. training    static-fmea and fmea-net, both given the mis-specified prior, same seed and
//                  budget; fmea-net calibrates its tables online from the world's events
//   4. evaluation  both policies frozen on the PM suite (fmea-net keeps calibrating)
//   5. figures     Fig. 1 (maps at three densities) and Fig. 2 (training curves)
// Everything printed is also written under `out`: report.md, the runs' logs and checkpoints,
// eval-*.json, fig1_*.png, fig2_training.png.
#pragma once

#include <cstdint>
#include <string>

namespace fmea::experiments {

struct DemoOptions {
  std::string out = "demo-out";
  std::int64_t agent_steps = 300'000;  // per method
  int t_max = 500;                     // episode limit of the demo's worlds
  int eval_maps = 10;
  std::uint64_t seed = 1;
  int threads = 2;
};

// Runs the demo and returns the report (Markdown) it wrote to out/report.md.
std::string run_demo(const DemoOptions& options);

// Part 1 alone, as text.
std::string semantics_report();

}  // namespace fmea::experiments
