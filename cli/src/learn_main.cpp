// `fmeanet-learn`: the LibTorch half of the command line (train, eval). Users type
// `fmeanet train ...`; the front end hands these commands to this binary, so that the commands
// that need no networks never load LibTorch.
#include "learn_commands.hpp"
#include "values.hpp"

#include "fmea/env/headroom.hpp"
#include "fmea/env/recording.hpp"
#include "fmea/env/render.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/experiments/curves.hpp"
#include "fmea/experiments/demo.hpp"
#include "fmea/experiments/figures.hpp"
#include "fmea/experiments/reproduce.hpp"
#include "fmea/policy/distributed.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/export.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/progress.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <malloc.h>

#include <cstdlib>
#include <filesystem>
#include <iomanip>
#include <iostream>

namespace {

using namespace fmea;

struct TrainArgs {
  std::string method;
  std::string config_file;
  std::vector<std::string> sets;
  std::optional<std::uint64_t> seed;
  std::optional<std::int64_t> steps;
  std::string out;
  std::string resume;
  // Data parallel; unset: RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT from the environment.
  std::optional<int> rank, world_size, master_port;
  std::optional<std::string> master_addr;
  std::optional<double> dist_timeout;
};

struct EvalArgs {
  std::string checkpoint;
  policy::EvalOptions options;
  std::string out;
  // A reference policy instead of a checkpoint's network, in the world of --config / --set (as
  // train builds it) or of the checkpoint's config.json.
  std::string policy;
  std::string tables;
  std::optional<double> lambda;
  std::string config_file;
  std::vector<std::string> sets;
  // Episodes 0..record_episodes-1 drawn into this folder (record_command.cpp).
  std::string record;
  int record_episodes = 1;
};

// The files a training run reads, under the names of its config (a preset matches no file).
std::vector<cli::PathArg> run_inputs(const policy::TrainConfig& c) {
  return {{c.world_graph, "world_graph"}, {c.prior_graph, "prior_graph"}, {c.map_file, "map_file"}};
}

// reproduce and curves write everything under --out (runs, priors, tables, logs): no file named
// by a --set ("map_file=...", "fmea-net:prior_graph=...") may lie there. A --set that is not a
// key=value of a file field is left to the command, which refuses a bad one with its message.
void refuse_set_files_inside_out(const std::vector<std::string>& sets, const std::string& out) {
  const std::vector<cli::PathArg> file_fields = run_inputs(policy::TrainConfig{});
  std::vector<cli::PathArg> inputs;
  for (const std::string& assignment : sets) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos) continue;
    std::string key = assignment.substr(0, eq);
    if (const auto colon = key.find(':'); colon != std::string::npos) key.erase(0, colon + 1);
    for (const cli::PathArg& field : file_fields) {
      if (field.flag != key) continue;
      inputs.push_back({assignment.substr(eq + 1), "--set " + assignment.substr(0, eq)});
    }
  }
  cli::refuse_outputs_over_inputs({{out, "--out", /*folder=*/true}}, inputs);
}

policy::TrainConfig build_config(const TrainArgs& a) {
  policy::TrainConfig c;
  if (!a.config_file.empty()) c = policy::load_config_file(a.config_file);
  if (!a.method.empty()) policy::apply_method(&c, a.method);
  for (const auto& s : a.sets) policy::set_assignment(&c, s);
  if (a.seed) c.seed = *a.seed;
  if (a.steps) c.total_agent_steps = *a.steps;
  if (!a.out.empty()) c.out = a.out;
  return c;
}

policy::DistributedOptions distributed_options(const TrainArgs& a) {
  auto o = policy::distributed_options_from_environment();
  if (a.rank) o.rank = *a.rank;
  if (a.world_size) o.world_size = *a.world_size;
  if (a.master_addr) o.master_addr = *a.master_addr;
  if (a.master_port) o.master_port = *a.master_port;
  if (a.dist_timeout) o.timeout_seconds = *a.dist_timeout;
  return o;
}

void run_train(const TrainArgs& a) {
  const auto dist = distributed_options(a);
  const auto comm = policy::connect(dist);
  const bool lead = comm->rank() == 0;
  if (comm->size() > 1 && lead) {
    std::cerr << "data parallel: " << comm->size() << " processes (" << dist.describe()
              << ")\n";
  }
  std::unique_ptr<policy::Trainer> trainer;
  if (!a.resume.empty()) {
    // A resumed run continues as its checkpoint's config.json says; only its total may change.
    for (const auto& [given, flag] :
         {std::pair{!a.method.empty(), "--method"}, {!a.config_file.empty(), "--config"},
          {!a.sets.empty(), "--set"}, {a.seed.has_value(), "--seed"}, {!a.out.empty(), "--out"}}) {
      if (given) {
        throw std::invalid_argument(std::string(flag) +
                                    " cannot be combined with --resume: the run continues as "
                                    "configured in " + a.resume +
                                    "/config.json (--steps may change its total)");
      }
    }
    // Locks the run's folder before reading: a run still training there refuses this one.
    trainer = policy::Trainer::resume(a.resume, comm, /*to_train=*/true);
    if (a.steps) trainer->set_total_agent_steps(*a.steps);
    if (lead) {
      std::cerr << "resuming " << trainer->config().method << " from " << a.resume
                << " at iteration " << trainer->iteration() << "\n";
    }
    if (trainer->agent_steps() >= trainer->config().total_agent_steps) {
      if (lead) {
        std::cout << "nothing to do: " << a.resume << " already has " << trainer->agent_steps()
                  << " agent-steps of the run's " << trainer->config().total_agent_steps
                  << " (--steps N trains it further)\n";
      }
      return;
    }
  } else {
    const policy::TrainConfig config = build_config(a);
    // What a run writes in its folder never replaces what it reads (its config, its graphs).
    const std::string& o = config.out;
    cli::refuse_outputs_over_inputs(
        {{o + "/config.json", "--out"}, {o + "/train.csv", "--out"},
         {o + "/train.jsonl", "--out"}, {o + "/checkpoint", "--out", /*folder=*/true}},
        [&] {
          auto inputs = run_inputs(config);
          inputs.push_back({a.config_file, "--config"});
          return inputs;
        }());
    trainer = std::make_unique<policy::Trainer>(config, comm);
  }
  // Nothing is written before the output folder's lock is taken (config.json comes with it): a
  // second run into a folder in use is refused before it changes anything there.
  trainer->claim_out_folder();
  const auto& c = trainer->config();
  if (!lead) {
    trainer->train(/*quiet=*/true);
    return;
  }
  std::cerr << "training " << c.method << " seed " << c.seed << " for " << c.total_agent_steps
            << " agent-steps on " << c.width << "x" << c.height << ", N=" << c.num_agents << ", "
            << c.density << " density; world " << c.world_graph << ", prior " << c.prior_graph
            << "; logs in " << c.out << "/train.csv\n";
  const auto last = trainer->train();
  std::cout << "done: " << trainer->agent_steps() << " agent-steps, " << trainer->iteration()
            << " iterations; last safe coverage " << std::fixed << std::setprecision(1)
            << 100.0 * last.safe_coverage << "%, violations " << last.violations
            << ", true risk " << std::setprecision(3) << last.true_risk << "; checkpoint "
            << c.out << "/checkpoint\n";
}

void print_eval(const policy::EvalResult& result) {
  std::cout << "suite " << result.suite << " (" << result.episodes.size() << " episodes), method "
            << result.method << "\n"
            << std::fixed << std::setprecision(2) << "  safe coverage  "
            << result.safe_coverage.mean << " +- " << result.safe_coverage.std << "\n"
            << "  violations     " << result.violations.mean << " +- " << result.violations.std
            << "\n"
            << "  true risk      " << result.true_risk.mean << " +- " << result.true_risk.std
            << "\n"
            << "  length         " << result.length.mean << " +- " << result.length.std << "\n"
            << std::setprecision(4);
  if (result.reference) {
    if (result.reference->policy == env::ReferencePolicy::kOracleRisk) {
      std::cout << "  planning tables " << result.reference->tables << " (lambda "
                << std::defaultfloat << result.reference->lambda << std::fixed
                << "), max error to truth "
                << result.calibration.max_error_to_truth << "\n";
    }
  } else {
    std::cout << "  deployed with " << result.deployed_tables << "; tables: KL to start "
              << result.calibration.kl_to_prior << ", max error to truth "
              << result.calibration.max_error_to_truth << "\n";
  }
  if (result.rounds.size() > 1) {
    std::cout << "  round  coverage  violations  true risk  max error to truth\n";
    for (const auto& r : result.rounds) {
      std::cout << "  " << std::setw(5) << r.round << std::setprecision(2) << std::setw(10)
                << r.safe_coverage << std::setw(12) << r.violations << std::setw(11)
                << r.true_risk << std::setprecision(4) << std::setw(20) << r.max_error_to_truth
                << "\n";
    }
  }
}

// The world a reference policy plays: the checkpoint's config, or the one train would build
// from --config and --set.
policy::TrainConfig reference_world(const EvalArgs& a) {
  if (!a.checkpoint.empty()) {
    if (!a.config_file.empty() || !a.sets.empty()) {
      throw std::invalid_argument("--config / --set cannot be combined with --checkpoint: the "
                                  "world is the checkpoint's (" + a.checkpoint + "/config.json)");
    }
    return policy::load_config_file(a.checkpoint + "/config.json");
  }
  TrainArgs train;
  train.config_file = a.config_file;
  train.sets = a.sets;
  return build_config(train);
}

// eval --record: the suite's first episodes played again one world at a time with the tables
// the deployment starts from, fixed, each drawn as DIR/episode-E.png, .gif and .html.
void record_episodes(const EvalArgs& a, policy::Trainer& trainer) {
  const bool shift = a.options.suite == "PM" && a.options.deployment == "shift";
  const std::string source = shift ? policy::suite_prior(a.options) : "";
  const semantics::Tables tables =
      shift ? semantics::tables_from_graph(semantics::load_graph_or_preset(source))
            : trainer.semantics().current();
  std::filesystem::create_directories(a.record);
  for (int e = 0; e < a.record_episodes; ++e) {
    const env::EpisodeRecording r =
        cli::record_policy_episode(trainer, a.checkpoint, tables, source, a.options, e);
    const std::string stem = a.record + "/episode-" + std::to_string(e);
    env::render_image(env::frame_scene(r, r.frames.size() - 1, 0), stem + ".png",
                      env::AnimationOptions{}.render);
    env::write_animation(r, stem + ".gif");
    env::write_animation(r, stem + ".html");
    std::cout << "recorded episode " << e << " (" << cli::recording_summary(r) << "): " << stem
              << ".png, .gif, .html\n";
  }
}

void run_eval(EvalArgs a) {
  cli::refuse_outputs_over_inputs({{a.out, "--out"}, {a.record, "--record", /*folder=*/true}},
                                  {{a.checkpoint, "--checkpoint", /*folder=*/true},
                                   {a.config_file, "--config"},
                                   {a.tables, "--tables"},
                                   {a.options.prior, "--prior"}});
  cli::refuse_non_regular_output(a.out, "--out");
  if (!a.record.empty() && !a.policy.empty()) {
    throw std::invalid_argument("--record draws a checkpoint's episodes; a reference policy's "
                                "are drawn by fmeanet render --policy P --animation FILE");
  }
  semantics::ProgressLine progress(std::cerr, "eval", "episodes");
  a.options.progress = progress.callback();
  policy::EvalResult result;
  if (!a.policy.empty()) {
    const auto policy = env::parse_reference_policy(a.policy);
    if (a.options.greedy) {
      throw std::invalid_argument("--greedy applies to a checkpoint's network, not to the "
                                  "reference policy " + a.policy);
    }
    if (policy != env::ReferencePolicy::kOracleRisk && (!a.tables.empty() || a.lambda)) {
      throw std::invalid_argument("--tables and --lambda apply to oracle-risk only, not to " +
                                  a.policy);
    }
    if (a.options.deployment_rounds != 1 || a.options.calib_max_step != 0.0 ||
        a.options.deployment != "trained") {
      throw std::invalid_argument("--deployment, --deployment-rounds and --calib-max-step apply "
                                  "to a checkpoint; a reference policy does not calibrate");
    }
    result = policy::evaluate_reference(reference_world(a), policy, a.tables,
                                        a.lambda.value_or(env::kDefaultRiskLambda), a.options);
  } else {
    if (a.checkpoint.empty()) {
      throw std::invalid_argument("eval needs --checkpoint DIR (a trained policy) or --policy "
                                  "oracle-safe|oracle-risk|local-greedy (a reference policy)");
    }
    for (const auto& [given, flag] :
         {std::pair{!a.tables.empty(), "--tables"}, {a.lambda.has_value(), "--lambda"},
          {!a.config_file.empty(), "--config"}, {!a.sets.empty(), "--set"}}) {
      if (given) {
        throw std::invalid_argument(std::string(flag) + " applies to --policy only; a "
                                    "checkpoint is evaluated in the world it was trained in");
      }
    }
    auto trainer = policy::Trainer::resume(a.checkpoint);
    const auto& c = trainer->config();
    if (a.options.suite == "PM" && a.options.deployment == "trained" &&
        c.prior_graph == c.world_graph) {
      std::cerr << "fmeanet eval: note: this checkpoint was trained with the world's own tables ("
                << c.world_graph << "); PM with --deployment trained then deploys them, which "
                << "tests no mismatch (use --deployment shift --prior P)\n";
    }
    result = policy::evaluate(trainer->network(), trainer->config(),
                              trainer->semantics().current(), a.options);
    if (!a.record.empty()) record_episodes(a, *trainer);
  }
  print_eval(result);
  if (!a.out.empty()) {
    semantics::write_file_atomic(a.out, policy::eval_result_to_json(result));
    std::cout << "wrote " << a.out << "\n";
  }
}

struct PolicyHeadroomArgs {
  std::string checkpoint;
  std::string prior = "paper-misspecified";
  policy::EvalOptions options;
  std::string out;
  bool quiet = false;
};

void run_policy_headroom(const PolicyHeadroomArgs& a) {
  if (a.options.suite == "SN") {
    throw std::invalid_argument(
        "policy-headroom: --suite SN adds noise; the headroom compares "
        "tables in the world as trained (ID, PM or UM)");
  }
  cli::refuse_outputs_over_inputs(
      {{a.out, "--out"}},
      {{a.checkpoint, "--checkpoint", /*folder=*/true}, {a.prior, "--prior"}});
  cli::refuse_non_regular_output(a.out, "--out");
  auto trainer = policy::Trainer::resume(a.checkpoint);
  const auto prior = semantics::tables_from_graph(semantics::load_graph_or_preset(a.prior));
  semantics::ProgressLine progress(std::cerr, "policy-headroom", "episodes");
  policy::EvalOptions options = a.options;
  if (!a.quiet) options.progress = progress.callback();
  const env::HeadroomReport report =
      policy::measure_policy_headroom(trainer->network(), trainer->config(), prior, options);
  if (!a.quiet) std::cout << "checkpoint " << a.checkpoint << "\n" << env::format_headroom(report);
  if (!a.out.empty()) {
    semantics::write_file_atomic(a.out, env::headroom_to_json(report).dump(2) + "\n");
    if (!a.quiet) std::cout << "wrote " << a.out << "\n";
  }
}

struct ExportArgs {
  std::string checkpoint;
  std::string out;
};

// The checkpoint's actor as TorchScript (policy/export.hpp), for torch.jit.load in PyTorch.
void run_export_torchscript(const ExportArgs& a) {
  cli::refuse_outputs_over_inputs({{a.out, "--out"}},
                                  {{a.checkpoint, "--checkpoint", /*folder=*/true}});
  cli::refuse_non_regular_output(a.out, "--out");
  auto trainer = policy::Trainer::resume(a.checkpoint);
  policy::export_torchscript(trainer->network(), a.out);
  const policy::NetworkShape& s = trainer->network()->shape();
  std::cout << "wrote " << a.out << ": the actor of " << a.checkpoint << " ("
            << trainer->config().method << ", " << (s.actor_gru ? "GRU" : "feedforward")
            << ", view " << s.view_channels << "x" << s.view_size << "x" << s.view_size
            << ", features " << s.agent_features << ")\n"
            << "  torch.jit.load('" << a.out << "')(view, features"
            << (s.actor_gru ? ", hidden) -> (logits, cause_probs, risk, hidden)"
                            : ") -> (logits, cause_probs, risk)")
            << "\n";
}

// The episodes a policy plays (which suite's maps, how many, their seeds, argmax or sampled),
// as eval and policy-headroom both take them.
void add_episode_options(CLI::App* command, policy::EvalOptions* options,
                         const std::string& suite_help, const std::string& seed_help) {
  command->add_option("--suite", options->suite, suite_help)->capture_default_str();
  command->add_option("--maps", options->num_maps, "maps")->capture_default_str();
  command->add_option("--split", options->heldout_split, "UM: held-out map set")
      ->capture_default_str();
  command->add_option("--episodes-per-map", options->episodes_per_map)->capture_default_str();
  command->add_option("--seed", options->seed, seed_help)->capture_default_str();
  command->add_flag("--greedy", options->greedy, "argmax actions");
}

// RANK / WORLD_SIZE of a launcher (torchrun, a scheduler) as the share of a reproduction.
void share_from_environment(experiments::ReproduceOptions* o) {
  const char* rank = std::getenv("RANK");
  const char* size = std::getenv("WORLD_SIZE");
  if (!rank && !size) return;
  if (!rank || !size) throw std::invalid_argument("RANK and WORLD_SIZE must be set together");
  try {
    o->rank = std::stoi(rank);
    o->world_size = std::stoi(size);
  } catch (const std::exception&) {
    throw std::invalid_argument(std::string("RANK and WORLD_SIZE must be integers, got '") + rank +
                                "' and '" + size + "'");
  }
}

}  // namespace

int main(int argc, char** argv) {
  // glibc's default thresholds return freed CNN buffers to the OS after each pass (measured up to
  // 7x slower); keep them (STACK.md).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);

  CLI::App app{"fmeanet-learn: training and evaluation of FMEA-Net policies (LibTorch)"};
  app.require_subcommand(1);
  auto train_args = std::make_shared<TrainArgs>();
  auto* train = app.add_subcommand("train", "Train a policy (MAPPO with the chosen method)");
  train->add_option("--method", train_args->method,
                    "task-only, scalar-penalty, static-fmea, fmea-net, ablation-no-tables, "
                    "ablation-no-severity, macpo, mappo-lagrangian (default fmea-net)");
  train->add_option("--config", train_args->config_file, "JSON config overriding the defaults")
      ->check(CLI::ExistingFile);
  train->add_option("--set", train_args->sets, "override one field: key=value (repeatable)");
  train->add_option("--seed", train_args->seed, "random seed");
  train->add_option("--steps", train_args->steps, "total agent-steps");
  train->add_option("--out", train_args->out, "output folder (logs, checkpoint)");
  train->add_option("--resume", train_args->resume, "continue from a checkpoint folder")
      ->check(CLI::ExistingDirectory);
  train->add_option("--rank", train_args->rank, "data parallel: this process (default $RANK, 0)");
  train->add_option("--world-size", train_args->world_size,
                    "data parallel: processes in the job (default $WORLD_SIZE, 1)");
  train->add_option("--master-addr", train_args->master_addr,
                    "data parallel: host of rank 0's rendezvous (default $MASTER_ADDR, 127.0.0.1)");
  train->add_option("--master-port", train_args->master_port,
                    "data parallel: its port (default $MASTER_PORT, 29500)");
  train->add_option("--dist-timeout", train_args->dist_timeout,
                    "data parallel: seconds before a missing or dead peer is an error (300)");
  train->callback([train_args] { run_train(*train_args); });

  auto eval_args = std::make_shared<EvalArgs>();
  auto* eval = app.add_subcommand(
      "eval", "Evaluate a checkpoint (policy frozen) or a reference policy on a suite");
  eval->add_option("--checkpoint", eval_args->checkpoint, "checkpoint folder")
      ->check(CLI::ExistingDirectory);
  eval->add_option("--policy", eval_args->policy,
                   "a reference policy instead of a checkpoint: oracle-safe, oracle-risk or "
                   "local-greedy (docs/env.md)");
  eval->add_option("--tables", eval_args->tables,
                   "oracle-risk: tables whose w_k it plans with (file or preset; default the "
                   "world's truth, in PM the prior)");
  eval->add_option("--lambda", eval_args->lambda,
                   "oracle-risk: steps of detour worth one unit of expected severity (default 50)");
  eval->add_option("--config", eval_args->config_file,
                   "--policy: training config JSON whose world is played (as train reads it)")
      ->check(CLI::ExistingFile);
  eval->add_option("--set", eval_args->sets,
                   "--policy: override one training-config field, key=value (repeatable)");
  add_episode_options(eval, &eval_args->options, "ID, UM, PM or SN",
                      "episode seeds (and local-greedy's draws)");
  eval->add_option("--prior", eval_args->options.prior,
                   "PM: prior tables (file or preset; default paper-misspecified)");
  eval->add_option("--deployment", eval_args->options.deployment,
                   "PM: 'trained' (deploy the tables the method ended training with) or 'shift' "
                   "(replace them by --prior at deployment); docs/reproduce.md")
      ->capture_default_str();
  eval->add_option("--deployment-rounds", eval_args->options.deployment_rounds,
                   "rounds of every map, calibration carried across them (nothing reset)")
      ->capture_default_str();
  eval->add_option("--calibrate-every", eval_args->options.calibrate_every,
                   "fmea-net: steps between test-time calibration updates")
      ->capture_default_str();
  eval->add_option("--calib-max-step", eval_args->options.calib_max_step,
                   "fmea-net: bound of one test-time calibration step (0 = as trained)")
      ->capture_default_str();
  eval->add_option("--t-max", eval_args->options.t_max,
                   "episode limit (0 = as trained, or the config's)");
  eval->add_option("--out", eval_args->out, "JSON report");
  eval->add_option("--record", eval_args->record,
                   "also draw the suite's first episodes into this folder: episode-E.png (the "
                   "trails), .gif and .html (every step), played again one world at a time with "
                   "the starting tables fixed");
  eval->add_option("--record-episodes", eval_args->record_episodes,
                   "how many episodes --record draws")
      ->check(cli::integer_in(1, 100))
      ->capture_default_str();
  eval->callback([eval_args] { run_eval(*eval_args); });

  auto headroom = std::make_shared<PolicyHeadroomArgs>();
  headroom->options.num_maps = 20;
  auto* policy_headroom = app.add_subcommand(
      "policy-headroom",
      "A trained policy's semantic headroom: its network plays the same episodes with the truth "
      "and with a prior as its (fixed) tables, both scored under the truth");
  policy_headroom->add_option("--checkpoint", headroom->checkpoint, "checkpoint folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  policy_headroom->add_option("--prior", headroom->prior, "the other tables (file or preset)")
      ->capture_default_str();
  add_episode_options(policy_headroom, &headroom->options,
                      "whose maps: ID or PM (the training maps), UM (held-out --split)",
                      "episode seeds (as fmeanet eval's)");
  policy_headroom->add_option("--out", headroom->out,
                              "write the report as JSON (the format of fmeanet headroom's)");
  policy_headroom->add_flag("--quiet", headroom->quiet, "no terminal output");
  policy_headroom->callback([headroom] { run_policy_headroom(*headroom); });

  auto export_args = std::make_shared<ExportArgs>();
  auto* export_ts = app.add_subcommand(
      "export-torchscript",
      "Write a checkpoint's actor as TorchScript: torch.jit.load(OUT)(view, features) gives its "
      "action logits, cause beliefs and risk in PyTorch, without fmeanet");
  export_ts->add_option("--checkpoint", export_args->checkpoint, "checkpoint folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  export_ts->add_option("--out", export_args->out, "the TorchScript file to write (actor.pt)")
      ->required();
  export_ts->callback([export_args] { run_export_torchscript(*export_args); });

  auto demo_options = std::make_shared<experiments::DemoOptions>();
  auto* demo = app.add_subcommand(
      "demo", "FMEA-Net vs Static-FMEA under prior mismatch: semantics, calibration, training, "
              "evaluation, figures");
  demo->add_option("--out", demo_options->out, "output folder")->capture_default_str();
  demo->add_option("--steps", demo_options->agent_steps, "agent-steps per method")
      ->capture_default_str();
  demo->add_option("--shaping-warmup", demo_options->shaping_warmup,
                   "agent-steps over which the shaping weights ramp in (train's shaping_warmup)")
      ->capture_default_str();
  demo->add_option("--t-max", demo_options->t_max, "episode limit")->capture_default_str();
  demo->add_option("--maps", demo_options->eval_maps, "evaluation maps")->capture_default_str();
  demo->add_option("--seed", demo_options->seed)->capture_default_str();
  demo->callback([demo_options] { experiments::run_demo(*demo_options); });

  auto repro = std::make_shared<experiments::ReproduceOptions>();
  auto repro_rank = std::make_shared<std::optional<int>>();
  auto repro_size = std::make_shared<std::optional<int>>();
  auto* reproduce = app.add_subcommand(
      "reproduce", "Train and evaluate what the paper's tables need; write them beside the "
                   "paper's numbers (OUT/table_*.md, .csv, RESULTS.md, figures)");
  reproduce->add_option("--table", repro->tables, "II III IV V VI VII VIII IX or all (repeatable)")
      ->delimiter(',')
      ->capture_default_str();
  reproduce->add_option("--preset", repro->preset, "tiny, quick or paper")->capture_default_str();
  reproduce->add_option("--seeds", repro->seeds, "training seeds 1..K")->capture_default_str();
  reproduce->add_option("--out", repro->out, "output folder")->capture_default_str();
  reproduce->add_option("--jobs", repro->jobs, "runs at once (processes)")->capture_default_str();
  reproduce->add_option("--threads", repro->threads,
                        "LibTorch threads per run (0 = cores / jobs)")
      ->capture_default_str();
  reproduce->add_option("--set", repro->sets,
                        "key=value for every training run, METHOD:key=value for that method's "
                        "(repeatable)");
  reproduce->add_option("--rank", *repro_rank, "this process's share (default: $RANK)");
  reproduce->add_option("--world-size", *repro_size, "number of shares (default: $WORLD_SIZE)");
  reproduce->add_flag("--dry-run", repro->dry_run,
                      "print the jobs and an estimated wall time (from a probe of a few "
                      "training iterations per kind of run), run nothing");
  reproduce->add_flag("!--no-estimate", repro->estimate,
                      "with --dry-run: list the jobs only, no probe");
  reproduce->callback([repro, repro_rank, repro_size, argc, argv] {
    share_from_environment(repro.get());
    if (*repro_rank) repro->rank = **repro_rank;
    if (*repro_size) repro->world_size = **repro_size;
    refuse_set_files_inside_out(repro->sets, repro->out);
    repro->learn_exe = std::filesystem::read_symlink("/proc/self/exe").string();
    repro->command_line = "fmeanet";
    for (int i = 1; i < argc; ++i) repro->command_line += std::string(" ") + argv[i];
    const int rc = experiments::run_reproduce(*repro);
    if (rc != 0) std::exit(rc);
  });

  auto curves_options = std::make_shared<experiments::CurvesOptions>();
  auto* curves = app.add_subcommand(
      "curves", "Train methods for several seeds; plot safe coverage and violations against "
                "agent-steps with the reference planners as lines (OUT/curves_*.png, .csv, .md)");
  curves->add_option("--preset", curves_options->preset, "tiny, quick or paper")
      ->capture_default_str();
  curves->add_option("--methods", curves_options->methods, "methods, comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  curves->add_option("--seeds", curves_options->seeds, "training seeds 1..K")
      ->capture_default_str();
  curves->add_option("--out", curves_options->out,
                     "output folder (runs in OUT/runs, as reproduce lays them out)")
      ->capture_default_str();
  curves->add_option("--jobs", curves_options->jobs, "runs at once (processes)")
      ->capture_default_str();
  curves->add_option("--threads", curves_options->threads,
                     "LibTorch threads per run (0 = cores / jobs)")
      ->capture_default_str();
  curves->add_option("--set", curves_options->sets,
                     "key=value for every training run, METHOD:key=value for that method's "
                     "(repeatable)");
  curves->add_option("--reference-maps", curves_options->reference_maps,
                     "ID maps the reference planners play (0 = the preset's eval maps)")
      ->capture_default_str();
  curves->add_option("--lambda", curves_options->lambda, "oracle-risk's weight of w_k")
      ->capture_default_str();
  curves->add_option("--smooth", curves_options->smooth,
                     "logged iterations in the trailing mean (1 = none)")
      ->capture_default_str();
  curves->add_flag("--dry-run", curves_options->dry_run,
                   "print the runs and an estimated wall time (from a probe of a few training "
                   "iterations per kind of run), train nothing");
  curves->add_flag("!--no-estimate", curves_options->estimate,
                   "with --dry-run: list the runs only, no probe");
  curves->callback([curves_options, argc, argv] {
    refuse_set_files_inside_out(curves_options->sets, curves_options->out);
    curves_options->learn_exe = std::filesystem::read_symlink("/proc/self/exe").string();
    curves_options->command_line = "fmeanet";
    for (int i = 1; i < argc; ++i) curves_options->command_line += std::string(" ") + argv[i];
    const int rc = experiments::run_curves(*curves_options);
    if (rc != 0) std::exit(rc);
  });

  auto deploy_prefix = std::make_shared<std::string>();
  auto deploy_reports = std::make_shared<std::vector<std::string>>();
  auto* deploy_fig = app.add_subcommand(
      "deployment-figure",
      "Table error and true J_risk against the deployment round, one line per eval report "
      "(fmeanet eval --deployment-rounds K): PREFIX_table_error.png, PREFIX_true_risk.png");
  deploy_fig->add_option("--out", *deploy_prefix, "output prefix (PREFIX or PREFIX.svg/.pdf)")
      ->required();
  deploy_fig->add_option("reports", *deploy_reports, "LABEL=REPORT.json, one per line drawn")
      ->required();
  deploy_fig->callback([deploy_prefix, deploy_reports] {
    std::vector<std::pair<std::string, std::string>> labelled;
    for (const auto& r : *deploy_reports) {
      const auto eq = r.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == r.size()) {
        throw std::invalid_argument("deployment-figure: '" + r + "': expected LABEL=REPORT.json");
      }
      labelled.emplace_back(r.substr(0, eq), r.substr(eq + 1));
    }
    std::vector<cli::PathArg> outputs, inputs;
    for (const auto& path : experiments::deployment_figure_paths(*deploy_prefix)) {
      outputs.push_back({path, "--out"});
    }
    for (const auto& [label, path] : labelled) inputs.push_back({path, "report " + label});
    cli::refuse_outputs_over_inputs(outputs, inputs);
    for (const auto& path : experiments::plot_deployment(labelled, *deploy_prefix)) {
      std::cout << "wrote " << path << "\n";
    }
  });

  fmea::cli::register_frontier_command(app);
  fmea::cli::register_render_policy_command(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return cli::exit_on_parse_error(app, e);
  } catch (const std::exception& e) {
    return cli::exit_on_error(e);
  }
  return 0;
}
