// The paper's tables as data: which training run and evaluation fills each cell, and the paper's
// numbers beside it. Shared by the planner (which jobs to run) and the writer (what to print).
#pragma once

#include "fmea/experiments/reproduce.hpp"

#include <optional>
#include <string>
#include <vector>

namespace fmea::experiments::internal {

// The paper's mean +- std of one metric.
struct PaperValue {
  double mean = 0.0;
  double std = 0.0;
};

// The paper's three metrics of one cell: safe coverage, violations, cumulative risk.
struct PaperCell {
  PaperValue coverage, violations, risk;
};

// One group of three metric columns of a row (Table III has four, one per suite).
struct Group {
  std::string column;           // "" for single-group tables, else the suite
  policy::TrainConfig train;    // seed set per seed by the planner
  policy::EvalOptions eval;
  std::optional<PaperCell> paper;
};

struct Row {
  std::vector<std::string> labels;  // one per label column
  std::vector<Group> groups;
};

struct TableSpec {
  std::string id;     // "II"
  std::string title;  // the paper's caption, shortened
  std::string protocol;
  std::vector<std::string> label_columns;
  std::vector<Row> rows;
  // Leading label columns that name the world a row plays (Table IV: map and N, Table V: the
  // density); the reference planners' rows copy them.
  int world_labels = 0;
};

// Tables II-VI and IX. (VII and VIII are tables of tables; see calibration_runs.)
TableSpec table_spec(const std::string& id, const ReproducePreset& preset,
                     const ReproduceOptions& options);

// The fmea-net training runs (one per seed, seed unset) whose tables Tables VII and VIII show.
policy::TrainConfig calibration_run(const ReproducePreset& preset,
                                    const ReproduceOptions& options);

// The training config every run starts from: defaults, the method, the preset, --set.
policy::TrainConfig base_config(const std::string& method, const ReproducePreset& preset,
                                const ReproduceOptions& options);

// Methods that never read the prior (trained once for all priors).
bool uses_prior(const policy::TrainConfig& config);

// The run the plan trains for `config` and `seed`: that seed, the prior set to one fixed value
// for methods that never read it (so that one run serves every prior), and `out` its folder
// OUT/runs/<W>x<H>-n<N>-<density>/<prior or any-prior>/<method>/seed<k>. The planner and every
// reader of a run's files go through this.
policy::TrainConfig planned_run(policy::TrainConfig config, int seed, const std::string& out);
// eval-<suite>[-split<k>][-<prior>].json
std::string eval_file(const policy::EvalOptions& options);
// "true", "mis", a corruption's name, or the file's stem.
std::string prior_tag(const std::string& prior);

// The corruption operators of Table VI, in the paper's order, and where their priors are written.
const std::vector<std::string>& corruption_kinds();
std::string corrupted_prior_path(const std::string& out, const std::string& kind);

}  // namespace fmea::experiments::internal
