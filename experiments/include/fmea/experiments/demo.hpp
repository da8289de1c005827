// The main job of `make demo`: FMEA-Net against Static-FMEA under prior mismatch, in a world
// where knowing which hazard is dangerous matters: the quick preset's world (10x10, N = 3,
// T_max 200, its learner settings) in the rooms layout with mismatch doorways (docs/env.md), where
// the safe rooms are reached only through doorways of different causes and the prior ranks each
// doorway pair the wrong way.
//
//   1. semantics   the world's true tables and the expert's mis-specified prior side by side,
//                  where the prior is wrong, a diagnosis, the FMEA worksheet
//   2. calibration 20,000 diagnostic events simulated from the truth; offline calibration of the
//                  prior (Ceres): which links it corrected, from what to what
//   3. headroom    before any training: the oracle-risk planner on the PM test episodes, planning
//                  with the truth vs with the prior, both scored under the truth (env/headroom.hpp),
//                  and the planners' frontier of those episodes (env/frontier.hpp)
//   4. training    static-fmea and fmea-net, both given the mis-specified prior, same seed and
//                  budget, the shaping ramped in over the first shaping_warmup agent-steps (the
//                  learner recipe of issue 27); fmea-net calibrates its tables online from the
//                  world's events; the largest table error to the truth over training
//   5. evaluation  both policies frozen on the PM suite (fmea-net keeps calibrating), beside the
//                  two planners, each with its coverage gap at equal risk to the frontier; hazard
//                  entries per episode by cause for all four, and each one's first test episode
//                  drawn with its trails (which hazards it crossed)
//   6. figures     training curves, table error over training, the crossings, Fig. 1
// Everything printed is also written under `out`: report.md, the runs' logs and checkpoints,
// eval-*.json, crossings_*.png, table_error_training.png, fig1_*.png, fig2_training.png.
#pragma once

#include <cstdint>
#include <string>

namespace fmea::experiments {

struct DemoOptions {
  std::string out = "demo-out";
  std::int64_t agent_steps = 1'500'000;  // per method
  // TrainConfig::shaping_warmup of both runs: measured in the rooms world (docs/RESULTS.md, "The
  // planners' frontier and the learners' coverage gap"), 0 left the policies in their rooms at
  // 600k agent-steps and spread them over 59-90% coverage at 1.5M.
  std::int64_t shaping_warmup = 1'000'000;
  int t_max = 200;                     // episode limit (the quick preset's)
  int eval_maps = 10;                  // PM test maps (of the 20 training maps)
  std::uint64_t seed = 1;
  int threads = 2;
};

// Runs the demo and returns the report (Markdown) it wrote to out/report.md.
std::string run_demo(const DemoOptions& options);

// Part 1 alone, as text.
std::string semantics_report();

}  // namespace fmea::experiments
