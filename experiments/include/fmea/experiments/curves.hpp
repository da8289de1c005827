// `fmeanet curves`: learning curves of several methods, with the reference planners as lines.
//
// Trains each method for seeds 1..K in the preset's world (the same run folders as
// `fmeanet reproduce` with the same --out, so runs are shared and an interrupted invocation
// resumes), then writes
//   OUT/curves.csv            per method and logged iteration: agent-steps, seeds, mean and std
//                             over seeds of the training episodes' safe coverage (%) and
//                             violations (a trailing mean over `smooth` iterations)
//   OUT/references.csv        oracle-safe, oracle-risk (true w_k) and local-greedy on the ID
//                             suite: safe coverage, violations, J_risk, episode length
//   OUT/curves_coverage.png   safe coverage against agent-steps, references as flat lines
//   OUT/curves_violations.png violations against agent-steps, the same
//   OUT/curves.md             the command, the world, the final points and the references
#pragma once

#include <string>
#include <vector>

namespace fmea::experiments {

struct CurvesOptions {
  std::string preset = "quick";  // reproduce_preset(): world and budget
  std::vector<std::string> methods = {"fmea-net", "task-only", "scalar-penalty"};
  int seeds = 3;
  std::string out = "curves-out";
  int jobs = 1;
  int threads = 0;  // LibTorch threads per job (0 = cores / jobs)
  std::vector<std::string> sets;  // key=value for every training run, after the preset
  int reference_maps = 0;         // ID maps the references play (0 = the preset's eval maps)
  double lambda = 50.0;           // oracle-risk's weight of w_k
  int smooth = 5;                 // iterations in the trailing mean (1 = none)
  std::string learn_exe;          // the fmeanet-learn binary that trains
  bool dry_run = false;
  // With dry_run: also estimate the wall time from a probe (a few training iterations of each
  // kind of run in this process; seconds to a minute).
  bool estimate = true;
  std::string command_line;

  bool is_valid(std::string* error) const;
};

// Returns the exit code: 0 when every run finished and the files were written.
int run_curves(const CurvesOptions& options);

}  // namespace fmea::experiments
