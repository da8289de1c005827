// `fmeanet reproduce`: the paper's Tables II-IX and Figures 1-2, trained and measured here.
//
// A reproduction is a plan of independent jobs, each an ordinary `fmeanet train` or
// `fmeanet eval` run in its own process (so `--jobs N` runs N at once, and an interrupted
// reproduction continues where it stopped):
//   train  OUT/runs/<W>x<H>-n<N>-<density>/<prior>/<method>/seed<k>/   (logs, checkpoint)
//   eval   that folder's eval-<suite>[-<variant>].json
// Runs shared by several tables are trained once: a run is named by everything that differs
// between runs (size, agents, density, prior, method, seed); the rest comes from the preset.
// A finished run is reused, an unfinished one resumed, one trained with other settings is an
// error naming the field. Then every table is written as OUT/table_<ID>.md and .csv, the
// paper's numbers beside ours, and all of them with the protocol in OUT/RESULTS.md.
//
// Protocol (the paper leaves these open; docs/RESULTS.md discusses them):
//   training prior   "mis" = paper-misspecified (the trainer's default), "true" = paper-true,
//                    or a corruption of the truth (Table VI). Methods without semantics
//                    (task-only, scalar-penalty, macpo) ignore the prior and are trained once.
//   II    5 methods, prior mis, evaluated on held-out split 1 with the tables each method ended
//         training with
//   III   ID, UM (split 0), SN: prior true; PM: prior mis, each method restarting from it
//   IV    fmea-net at the preset's (map side, N) grid, prior mis, held-out split 2
//   V     scalar-penalty, static-fmea, fmea-net at low/medium/high density, prior mis, split 3
//   VI    fmea-net, prior = each corruption operator applied to the truth, PM from that prior
//   VII, VIII  fmea-net's calibrated tables after training under prior mis (mean over seeds)
//              against the prior and the truth
//   IX    the ablation ladder at high density, prior mis, PM suite
// Every number is mean +- sample std over training seeds of the per-seed mean over the suite's
// test episodes; all seeds and methods play the same test episodes (eval seed fixed).
#pragma once

#include "fmea/policy/config.hpp"
#include "fmea/policy/evaluate.hpp"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace fmea::experiments {

// World and budget of a whole reproduction.
struct ReproducePreset {
  std::string name;
  int size = 20;  // square maps
  int num_agents = 5;
  int t_max = 2500;
  std::int64_t agent_steps = 2'000'000;  // per training run
  int eval_maps = 10;
  int episodes_per_map = 1;
  std::vector<std::pair<int, int>> scale_grid;  // Table IV: (map side, N)
  std::vector<std::string> sets;                // further TrainConfig key=value of every run
  std::string description;
};

// The preset's description as the runs had it: with the user's --set assignments after it
// ("...; over the preset, every run (or the named method's): total_agent_steps=1500000"), so that
// a table header never states the preset's budget for runs trained with another.
std::string preset_text(const ReproducePreset& preset, const std::vector<std::string>& sets);

// "tiny" (the regression check of `make test`), "quick", "paper".
const std::vector<std::string>& preset_names();
// Throws std::invalid_argument naming the known presets.
ReproducePreset reproduce_preset(const std::string& name);

// "II" ... "IX"; "all" expands to these.
const std::vector<std::string>& table_ids();

struct ReproduceOptions {
  std::vector<std::string> tables = {"all"};
  std::string preset = "quick";
  int seeds = 3;  // training seeds 1..seeds
  std::string out = "reproduce-out";
  int jobs = 1;        // processes at once
  int threads = 0;     // LibTorch threads per job (0 = cores / jobs, at least 1)
  int rank = 0;        // this process's share of the jobs (RANK / WORLD_SIZE)
  int world_size = 1;
  std::string learn_exe;          // the fmeanet-learn binary that runs the jobs
  std::vector<std::string> sets;  // key=value applied to every training run, after the preset
  bool dry_run = false;           // write the plan, run nothing
  // With dry_run: also estimate the wall time from a probe (a few training iterations of each
  // kind of run and one evaluation round, in this process; seconds to a minute).
  bool estimate = true;
  std::string command_line;       // recorded in RESULTS.md

  bool is_valid(std::string* error) const;
};

struct TrainJob {
  std::string dir;  // OUT/runs/...
  policy::TrainConfig config;
};

struct EvalJob {
  std::string path;  // the JSON report
  int train = 0;     // index into Plan::train
  policy::EvalOptions options;
};

struct Plan {
  std::vector<std::string> tables;  // expanded, in order
  ReproducePreset preset;
  std::vector<TrainJob> train;
  std::vector<EvalJob> eval;
};

// The jobs the chosen tables need, shared runs merged. Writes nothing.
// Throws std::invalid_argument for an unknown table, preset or a bad --set.
Plan make_plan(const ReproduceOptions& options);

// Runs the plan (this rank's share of it), then writes the tables whose inputs are all present.
// Returns the process exit code: 0 when every job of this rank succeeded and every table was
// written, 1 otherwise (with the reasons on stderr and in OUT/reproduce.log).
int run_reproduce(const ReproduceOptions& options);

// Writes OUT/table_<ID>.{md,csv} for every table of the plan from the reports present, and
// OUT/RESULTS.md. Returns the tables that had missing inputs (cells shown as "missing").
std::vector<std::string> write_tables(const Plan& plan, const ReproduceOptions& options,
                                      double wall_seconds);

}  // namespace fmea::experiments
