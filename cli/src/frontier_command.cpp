// `fmeanet frontier`: the planners' frontier of a suite's world (fmea/env/frontier.hpp) and where
// trained policies stand against it (their coverage gap at equal risk). Part of fmeanet-learn:
// a learner given as a checkpoint is evaluated here, on the frontier's own episodes.
#include "learn_commands.hpp"

#include "commands.hpp"
#include "values.hpp"

#include "fmea/env/frontier.hpp"
#include "fmea/experiments/figures.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/progress.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

namespace fmea::cli {
namespace {

struct FrontierArgs {
  std::string config_file;
  std::vector<std::string> sets;
  policy::EvalOptions options;
  std::string prior;
  std::vector<double> cell_worths;
  double lambda = env::kDefaultRiskLambda;
  std::string crossing_cost = "dwell";
  std::vector<std::string> learners;  // LABEL=CHECKPOINT_DIR or LABEL=EVAL_REPORT.json
  std::string out;
};

struct Learner {
  std::string label, source;
  double safe_coverage = 0.0, j_risk = 0.0;  // percent, per episode
};

// A --learner value: LABEL and the checkpoint folder or report it names.
struct LearnerSource {
  std::string label, path;
  bool checkpoint = false;  // path is a folder
};

std::vector<LearnerSource> learner_sources(const std::vector<std::string>& texts) {
  std::vector<LearnerSource> out;
  for (const auto& text : texts) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == text.size()) {
      throw CliError("--learner '" + text +
                     "': expected LABEL=CHECKPOINT_DIR or LABEL=REPORT.json");
    }
    const std::string path = text.substr(eq + 1);
    out.push_back({text.substr(0, eq), path, std::filesystem::is_directory(path)});
  }
  return out;
}

// The world: --config / --set as train builds it, else the first checkpoint learner's.
policy::TrainConfig frontier_world(const FrontierArgs& a,
                                   const std::vector<LearnerSource>& learners) {
  if (!a.config_file.empty() || !a.sets.empty()) {
    policy::TrainConfig c;
    if (!a.config_file.empty()) c = policy::load_config_file(a.config_file);
    for (const auto& s : a.sets) policy::set_assignment(&c, s);
    return c;
  }
  for (const auto& l : learners) {
    if (l.checkpoint) return policy::load_config_file(l.path + "/config.json");
  }
  throw CliError("frontier needs the world: --config FILE / --set key=value (as train reads "
                 "them), or a --learner LABEL=CHECKPOINT_DIR whose config.json it is");
}

// An eval report's point, after checking that it played the frontier's episodes.
Learner read_report(const std::string& label, const std::string& path,
                    const policy::EvalOptions& o) {
  const nlohmann::json j = semantics::parse_json_strict(semantics::read_file(path), path);
  const nlohmann::json expected = policy::eval_options_to_json(o);
  for (const char* key : {"suite", "num_maps", "heldout_split", "episodes_per_map", "seed",
                          "t_max"}) {
    if (!j.contains("options") || !j["options"].contains(key) ||
        j["options"][key] != expected[key]) {
      throw CliError(path + ": options." + key + " is " +
                     (j.contains("options") && j["options"].contains(key)
                          ? j["options"][key].dump()
                          : std::string("missing")) +
                     ", the frontier plays " + expected[key].dump() +
                     " (give the same --suite, --maps, --split, --episodes-per-map, --seed, "
                     "--t-max)");
    }
  }
  Learner l{label, path};
  try {
    l.safe_coverage = j.at("safe_coverage_percent").at("mean").get<double>();
    l.j_risk = j.at("true_risk").at("mean").get<double>();
  } catch (const nlohmann::json::exception&) {
    throw CliError(path + ": expected an evaluation report (fmeanet eval --out) with "
                   "safe_coverage_percent.mean and true_risk.mean");
  }
  return l;
}

void run_frontier(const FrontierArgs& a) {
  if (a.out.empty()) throw CliError("--out DIR is required (frontier.json, frontier.png)");
  const std::vector<LearnerSource> sources = learner_sources(a.learners);
  // Nothing is written over an input or into a checkpoint folder.
  std::vector<PathArg> inputs = {{a.config_file, "--config"}, {a.prior, "--prior"}};
  for (const auto& l : sources) inputs.push_back({l.path, "--learner " + l.label, l.checkpoint});
  refuse_outputs_over_inputs({{a.out, "--out", /*folder=*/false},
                              {a.out + "/frontier.json", "--out"},
                              {a.out + "/frontier.png", "--out"}},
                             inputs);
  if (a.options.suite == "SN") {
    throw CliError("--suite SN adds noise the planners do not model; use ID, PM or UM");
  }
  const policy::TrainConfig config = frontier_world(a, sources);
  const env::EnvConfig world = policy::suite_env_config(config, a.options);
  const std::string prior_name = !a.prior.empty()          ? a.prior
                                 : a.options.suite == "PM" ? policy::suite_prior(a.options)
                                                           : config.prior_graph;
  const semantics::Tables prior =
      semantics::tables_from_graph(semantics::load_graph_or_preset(prior_name));
  env::FrontierOptions fo;
  if (!a.cell_worths.empty()) fo.cell_worths = a.cell_worths;
  fo.lambda = a.lambda;
  fo.crossing_cost = parse_flag("--crossing-cost", [&] {
    return env::parse_crossing_cost(a.crossing_cost);
  });
  fo.episodes_per_map = a.options.episodes_per_map;
  fo.seed = a.options.seed;
  std::string error;
  if (!fo.is_valid(&error)) throw CliError(error);
  semantics::ProgressLine progress(std::cerr, "frontier", "episodes");
  fo.progress = progress.callback();
  const env::FrontierReport report = env::measure_frontier(world, &prior, fo);
  std::cout << env::format_frontier(report);

  std::vector<Learner> learners;
  const std::string world_json = env::env_config_to_json(world);
  for (const auto& l : sources) {
    if (!l.checkpoint) {
      learners.push_back(read_report(l.label, l.path, a.options));
      continue;
    }
    auto trainer = policy::Trainer::resume(l.path);
    if (env::env_config_to_json(policy::suite_env_config(trainer->config(), a.options)) !=
        world_json) {
      throw CliError("--learner " + l.label + ": " + l.path + " was trained in another world "
                     "than the frontier's (its config.json's env settings differ)");
    }
    const policy::EvalResult r = policy::evaluate(trainer->network(), trainer->config(),
                                                  trainer->semantics().current(), a.options);
    learners.push_back({l.label, l.path, r.safe_coverage.mean, r.true_risk.mean});
  }

  nlohmann::json points = nlohmann::json::array();
  std::vector<experiments::PolicyPoint> drawn;
  if (!learners.empty()) {
    std::cout << "  coverage gap at equal risk (frontier with " << report.with_truth.tables
              << "):\n";
  }
  for (const auto& l : learners) {
    const env::CoverageGap gap = env::coverage_gap(report, l.safe_coverage, l.j_risk);
    std::cout << std::fixed << std::setprecision(2) << "    " << std::left << std::setw(20)
              << l.label << std::right << " coverage " << l.safe_coverage << "% at J_risk "
              << l.j_risk << "; frontier " << gap.frontier_coverage << "%, gap " << gap.gap
              << " points" << (gap.beyond_sweep ? " (past the sweep's riskiest planner)" : "")
              << "\n";
    nlohmann::json p = env::coverage_gap_to_json(gap);
    p["label"] = l.label;
    p["source"] = l.source;
    points.push_back(p);
    drawn.push_back({l.label, l.j_risk, l.safe_coverage});
  }
  nlohmann::json out = env::frontier_to_json(report);
  out["suite"] = policy::eval_options_to_json(a.options);
  out["prior"] = prior_name;
  out["learners"] = points;
  std::filesystem::create_directories(a.out);
  semantics::write_file_atomic(a.out + "/frontier.json", out.dump(2) + "\n");
  experiments::plot_frontier(report, drawn, a.out + "/frontier.png");
  std::cout << "wrote " << a.out << "/frontier.json, " << a.out << "/frontier.png\n";
}

}  // namespace

void register_frontier_command(CLI::App& app) {
  auto a = std::make_shared<FrontierArgs>();
  auto* cmd = app.add_subcommand(
      "frontier",
      "The planners' frontier: oracle-risk's safe coverage against true J_risk as the worth of a "
      "covered cell is swept, planning with the truth and a prior; trained policies' coverage gap "
      "at equal risk (OUT/frontier.json, OUT/frontier.png)");
  cmd->add_option("--config", a->config_file, "training config JSON whose world is played")
      ->check(CLI::ExistingFile);
  cmd->add_option("--set", a->sets, "override one training-config field, key=value (repeatable)");
  cmd->add_option("--learner", a->learners,
                  "LABEL=CHECKPOINT_DIR (evaluated here on the same episodes) or "
                  "LABEL=REPORT.json (fmeanet eval --out of the same suite and episodes); "
                  "repeatable");
  cmd->add_option("--suite", a->options.suite, "whose maps: ID, PM (the training maps) or UM")
      ->capture_default_str();
  cmd->add_option("--maps", a->options.num_maps, "maps")->capture_default_str();
  cmd->add_option("--split", a->options.heldout_split, "UM: held-out map set")
      ->capture_default_str();
  cmd->add_option("--episodes-per-map", a->options.episodes_per_map)->capture_default_str();
  cmd->add_option("--seed", a->options.seed, "episode seeds (as fmeanet eval's)")
      ->capture_default_str();
  cmd->add_option("--t-max", a->options.t_max, "episode limit (0 = the config's)");
  cmd->add_option("--prior", a->prior,
                  "the second sweep's planning tables (default: PM's prior in PM, else the "
                  "config's prior_graph); also the PM tables a checkpoint deploys")
      ->each([a](const std::string& p) { a->options.prior = p; });
  cmd->add_option("--worths", a->cell_worths,
                  "cell_worth values to sweep, comma-separated, >= 0, inf = never decline "
                  "(default 0, 41 log-spaced from 0.001 to 1, inf)")
      ->delimiter(',');
  cmd->add_option("--lambda", a->lambda, "oracle-risk's steps of detour per unit of w_k")
      ->check(finite_number())
      ->capture_default_str();
  cmd->add_option("--crossing-cost", a->crossing_cost, "dwell or step (fmeanet headroom --help)")
      ->capture_default_str();
  cmd->add_option("--out", a->out, "output folder")->required();
  cmd->callback([a] { run_frontier(*a); });
}

}  // namespace fmea::cli
