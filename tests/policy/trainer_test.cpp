#include "fmea/env/map.hpp"
#include "fmea/env/vec_env.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/distance.hpp"
#include "fmea/semantics/folder_lock.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "tiny_world.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

namespace fmea::policy {
namespace {

// tiny_world with 8 worlds, seeded, in its own folder.
TrainConfig tiny(const std::string& method, std::uint64_t seed, const std::string& name) {
  TrainConfig c = tiny_world(method);
  c.seed = seed;
  c.num_envs = 8;
  // More and larger steps than the paper's defaults, so that 60k agent-steps visibly learn.
  c.actor_lr = 1e-3;
  c.epochs = 4;
  c.hidden = 64;
  c.total_agent_steps = 1'000'000;
  c.out = ::testing::TempDir() + "/fmeanet-" + name + "-" + std::to_string(seed);
  std::filesystem::remove_all(c.out);
  return c;
}

semantics::Tables preset(const std::string& name) {
  return semantics::tables_from_graph(semantics::load_preset(name));
}

torch::Tensor to_tensor(const semantics::Matrix& m) {
  auto t = torch::empty({m.rows(), m.cols()});
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) t[r][c] = static_cast<float>(m(r, c));
  }
  return t;
}

// One rollout's shaped reward, by hand: reward = task - beta * rho - penalty_beta * violation,
// plus gamma * V(final observation) at the step where an episode was truncated (for agents still
// active then). The critic is made a constant c and value normalization is off, so V = c.
TEST(Trainer, RolloutRewardIsTaskMinusShapingPlusTheTruncationBootstrap) {
  auto config = tiny("fmea-net", 9, "reward");
  config.beta = 0.7;
  config.penalty_beta = 0.3;
  config.value_normalization = false;
  config.t_max = 20;  // episodes truncate at rollout step 19 (of 32)
  // No abort (and no other effect): every agent is active to the end, and 2 agents cannot cover
  // 90% of a 10x10 map in 20 steps, so no episode terminates first.
  config.effect_kinds = "delay=none,coverage_loss=none,damage=none,abort=none";
  Trainer trainer(config);
  const float c = 0.5f;
  {
    torch::NoGradGuard no_grad;
    for (auto& p : trainer.network()->named_parameters()) {
      if (p.key() == "critic.6.weight") p.value().zero_();
      if (p.key() == "critic.6.bias") p.value().fill_(c);
    }
  }
  trainer.iterate();
  const Rollout& r = trainer.last_rollout();
  ASSERT_EQ(r.T, 32);
  const float gamma = static_cast<float>(config.gamma);
  int risky = 0, violated = 0;
  for (int t = 0; t < r.T; ++t) {
    for (int k = 0; k < r.K; ++k) {
      const auto i = static_cast<std::size_t>(t) * r.K + k;
      const float shaped = r.task_reward[i] - 0.7f * r.risk[i] - 0.3f * r.violation[i];
      const bool truncated = t == 19;
      EXPECT_NEAR(r.reward[i], shaped + (truncated ? gamma * c : 0.0f), 1e-5)
          << "step " << t << ", stream " << k;
      EXPECT_EQ(r.nonterminal[i], truncated ? 0.0f : 1.0f) << "step " << t << ", stream " << k;
      // A terminal step's return is its own reward (GAE: A = r - V, return = A + V).
      if (truncated) {
        EXPECT_NEAR(r.returns[i], r.reward[i], 1e-5);
      }
      risky += r.risk[i] > 0.01f;
      violated += r.violation[i] > 0.0f;
    }
  }
  // Both shaping terms were exercised, or the check above proves nothing about their signs.
  EXPECT_GT(risky, 0);
  EXPECT_GT(violated, 0);
}

// shaping_warmup ramps both shaping weights linearly in the agent-steps collected before the
// iteration: none in the first, half after half the warm-up, the full weights after it.
TEST(Trainer, ShapingWarmupRampsBothShapingWeightsFromZero) {
  auto config = tiny("fmea-net", 9, "reward-warmup");
  config.beta = 0.7;
  config.penalty_beta = 0.3;
  config.t_max = 1000;  // no truncation in the 4 x 32 rollout steps, so no bootstrap term
  config.effect_kinds = "delay=none,coverage_loss=none,damage=none,abort=none";
  const std::int64_t per_iteration =
      static_cast<std::int64_t>(config.rollout_steps) * config.num_envs * config.num_agents;
  config.shaping_warmup = 2 * per_iteration;
  Trainer trainer(config);
  for (const float share : {0.0f, 0.5f, 1.0f, 1.0f}) {
    trainer.iterate();
    const Rollout& r = trainer.last_rollout();
    ASSERT_EQ(static_cast<std::int64_t>(r.T) * r.K, per_iteration);
    int charged = 0;
    for (std::size_t i = 0; i < r.reward.size(); ++i) {
      const float shaped =
          r.task_reward[i] - share * (0.7f * r.risk[i] + 0.3f * r.violation[i]);
      EXPECT_NEAR(r.reward[i], shaped, 1e-5) << "share " << share << ", row " << i;
      charged += r.risk[i] > 0.01f;
    }
    EXPECT_GT(charged, 0) << "share " << share;  // or the check proves nothing
  }
  TrainConfig bad = tiny("fmea-net", 9, "reward-warmup-bad");
  bad.shaping_warmup = -1;
  std::string error;
  EXPECT_FALSE(bad.is_valid(&error));
  EXPECT_NE(error.find("shaping_warmup"), std::string::npos) << error;
}

// With shaping_reference "cheapest-cause" the shaping charges what the network's
// risk_above_cheapest_cause gives for the chosen move, which is at most rho and below it wherever
// the move is believed to enter a hazard; the rest of the reward is as above.
TEST(Trainer, CheapestCauseShapingChargesTheExcessOverTheCheapestCause) {
  auto config = tiny("static-fmea", 9, "reward-excess");
  config.beta = 0.7;
  config.shaping_reference = "cheapest-cause";
  config.t_max = 40;  // no truncation in the 32 rollout steps, so no bootstrap term
  config.effect_kinds = "delay=none,coverage_loss=none,damage=none,abort=none";
  Trainer trainer(config);
  trainer.iterate();
  const Rollout& r = trainer.last_rollout();
  const float cheapest = trainer.network()->fmea->cause_risk().min().item<float>();
  int below = 0;
  for (std::size_t i = 0; i < r.reward.size(); ++i) {
    EXPECT_NEAR(r.reward[i], r.task_reward[i] - 0.7f * r.shaping_risk[i], 1e-5) << "row " << i;
    EXPECT_GE(r.shaping_risk[i], -1e-6f) << "row " << i;
    EXPECT_LE(r.shaping_risk[i], r.risk[i] + 1e-6f) << "row " << i;
    // rho - excess = min_c w_c * P(hazard) <= min_c w_c.
    EXPECT_LE(r.risk[i] - r.shaping_risk[i], cheapest + 1e-6f) << "row " << i;
    below += r.risk[i] - r.shaping_risk[i] > 0.05f * cheapest;
  }
  EXPECT_GT(below, 0);  // moves into believed hazards were charged less than rho
}

TEST(Trainer, StaticFmeaNeverChangesTheTables) {
  Trainer trainer(tiny("static-fmea", 1, "static"));
  const auto prior = preset("paper-misspecified");
  for (int i = 0; i < 3; ++i) trainer.iterate();
  EXPECT_EQ(trainer.semantics().current().w_cm, prior.w_cm);
  EXPECT_EQ(trainer.semantics().current().w_me, prior.w_me);
  EXPECT_TRUE(torch::equal(trainer.network()->fmea->w_cm, to_tensor(prior.w_cm)));
  EXPECT_TRUE(torch::equal(trainer.network()->fmea->w_me, to_tensor(prior.w_me)));
}

TEST(Trainer, FmeaNetMovesTheMisSpecifiedEntriesTowardTheTruth) {
  auto config = tiny("fmea-net", 2, "calib");
  config.calib_max_step = 0.05;
  Trainer trainer(config);
  const auto prior = preset("paper-misspecified");
  const auto truth = preset("paper-true");
  IterationLog log;
  for (int i = 0; i < 8; ++i) log = trainer.iterate();
  const auto& now = trainer.semantics().current();
  ASSERT_GT(log.calibration_events, 100) << "too few diagnostic events to calibrate";
  // Entries where the prior is wrong by more than 0.1 (Tables VII-VIII, bold): the error shrinks.
  double before = 0.0, after = 0.0;
  int wrong = 0;
  for (int c = 0; c < 6; ++c) {
    for (int m = 0; m < 5; ++m) {
      if (std::abs(prior.w_cm(c, m) - truth.w_cm(c, m)) > 0.1) {
        before += std::abs(prior.w_cm(c, m) - truth.w_cm(c, m));
        after += std::abs(now.w_cm(c, m) - truth.w_cm(c, m));
        ++wrong;
      }
    }
  }
  EXPECT_EQ(wrong, 6);
  EXPECT_LT(after, before - 0.3) << "before " << before << ", after " << after;
  // The FMEA layer uses what the calibrator found.
  EXPECT_TRUE(torch::allclose(trainer.network()->fmea->w_cm, to_tensor(now.w_cm), 0, 1e-6));
  EXPECT_NEAR(log.calibration_max_change, semantics::distance(now, prior).max_abs, 1e-12);
}

TEST(Trainer, ResumeGivesTheSameResultAsAnUninterruptedRun) {
  auto config = tiny("fmea-net", 3, "resume");
  Trainer straight(config);
  for (int i = 0; i < 4; ++i) straight.iterate();

  Trainer first(config);
  for (int i = 0; i < 2; ++i) first.iterate();
  const std::string dir = config.out + "/ckpt";
  first.save_checkpoint(dir);
  auto resumed = Trainer::resume(dir);
  EXPECT_EQ(resumed->parameter_hash(), first.parameter_hash());
  EXPECT_EQ(resumed->iteration(), 2);
  for (int i = 0; i < 2; ++i) resumed->iterate();
  EXPECT_EQ(resumed->agent_steps(), straight.agent_steps());
  EXPECT_EQ(resumed->parameter_hash(), straight.parameter_hash());
  EXPECT_EQ(resumed->semantics().current().w_cm, straight.semantics().current().w_cm);
  EXPECT_EQ(resumed->semantics().current().w_me, straight.semantics().current().w_me);
}

// The iteration column of a train.csv.
std::vector<int> logged_iterations(const std::string& csv_path) {
  std::istringstream csv(semantics::read_file(csv_path));
  std::vector<int> iterations;
  std::string line;
  std::getline(csv, line);  // header
  while (std::getline(csv, line)) iterations.push_back(std::stoi(line.substr(0, line.find(','))));
  return iterations;
}

TEST(Trainer, AResumedRunLogsEachIterationOnceAndResumingAloneWritesNothing) {
  auto config = tiny("task-only", 5, "trim");
  config.total_agent_steps = 4 * 8 * 32 * 2;  // four iterations
  config.checkpoint_every = 2;
  {
    Trainer trainer(config);
    trainer.train(/*quiet=*/true);  // checkpoints after iterations 2 and 4
  }
  // Pretend the run crashed after iteration 2's checkpoint: restore it, then resume.
  Trainer partial(config);
  partial.iterate();
  partial.iterate();
  partial.save_checkpoint(config.out + "/checkpoint");
  auto resumed = Trainer::resume(config.out + "/checkpoint");
  // Loading (as `fmeanet eval` does, maybe while the run goes on) leaves the logs alone ...
  EXPECT_EQ(logged_iterations(config.out + "/train.csv"), (std::vector<int>{1, 2, 3, 4}));
  // ... training drops the rows after the checkpoint and logs iterations 3 and 4 again.
  resumed->train(/*quiet=*/true);
  EXPECT_EQ(logged_iterations(config.out + "/train.csv"), (std::vector<int>{1, 2, 3, 4}));
  std::string jsonl = semantics::read_file(config.out + "/train.jsonl");
  EXPECT_EQ(std::count(jsonl.begin(), jsonl.end(), '\n'), 4);
}

// One run per folder (issue 30, class 5): a second trainer into the folder of one that holds it
// is refused, naming the first, before it writes anything; the first's end frees the folder.
TEST(Trainer, ASecondRunIntoAFolderInUseIsRefusedBeforeItWritesAnything) {
  auto config = tiny("task-only", 7, "lock");
  config.total_agent_steps = 8 * 32 * 2;  // one iteration
  auto first = std::make_unique<Trainer>(config);
  first->claim_out_folder();
  const std::string config_json = semantics::read_file(config.out + "/config.json");
  auto other = config;
  other.seed = 8;
  Trainer second(other);
  EXPECT_THAT([&] { second.train(/*quiet=*/true); },
              ::testing::ThrowsMessage<semantics::FolderInUseError>(::testing::AllOf(
                  ::testing::HasSubstr(config.out + " is in use by another run (training run "
                                                    "(task-only, seed 7), pid "),
                  ::testing::HasSubstr("lock file " + config.out + "/.lock)"))));
  EXPECT_EQ(semantics::read_file(config.out + "/config.json"), config_json);
  EXPECT_FALSE(std::filesystem::exists(config.out + "/train.csv"));
  EXPECT_FALSE(std::filesystem::exists(config.out + "/checkpoint"));
  first.reset();
  second.train(/*quiet=*/true);
  EXPECT_EQ(logged_iterations(config.out + "/train.csv"), (std::vector<int>{1}));
  EXPECT_THAT(semantics::read_file(config.out + "/config.json"),
              ::testing::HasSubstr("\"seed\": 8"));
}

// Resuming to train takes the run's lock before it reads the checkpoint (a run still training
// would switch a newer one in under it); resuming to read (eval) takes none and writes nothing.
TEST(Trainer, ResumingToTrainARunStillTrainingIsRefusedAndReadingItIsNot) {
  auto config = tiny("task-only", 10, "resume-lock");
  auto running = std::make_unique<Trainer>(config);
  running->claim_out_folder();
  running->iterate();
  running->save_checkpoint(config.out + "/checkpoint");
  const std::string dir = config.out + "/checkpoint";
  EXPECT_THAT([&] { Trainer::resume(dir, nullptr, /*to_train=*/true); },
              ::testing::ThrowsMessage<semantics::FolderInUseError>(::testing::HasSubstr(
                  config.out + " is in use by another run (training run (task-only, seed 10)")));
  EXPECT_EQ(Trainer::resume(dir)->iteration(), 1);
  running.reset();  // the run ends (or is killed): the folder is free
  auto resumed = Trainer::resume(dir, nullptr, /*to_train=*/true);
  EXPECT_EQ(resumed->iteration(), 1);
  // It holds the folder from now on, before train() is called.
  Trainer other(config);
  EXPECT_THROW(other.claim_out_folder(), semantics::FolderInUseError);
}

// A FIFO where the run's log is (made by mistake, or by a tool that tails it) would block the
// read and every append: it is refused, naming it, at once.
TEST(Trainer, ALogThatIsNotARegularFileIsRefusedWithoutBlocking) {
  auto config = tiny("task-only", 9, "fifo-log");
  std::filesystem::create_directories(config.out);
  ASSERT_EQ(::mkfifo((config.out + "/train.csv").c_str(), 0600), 0);
  Trainer trainer(config);
  EXPECT_THAT([&] { trainer.train(/*quiet=*/true); },
              ::testing::ThrowsMessage<std::runtime_error>(::testing::HasSubstr(
                  config.out + "/train.csv: is a FIFO, expected a regular file")));
}

TEST(Trainer, EvaluationGivesTheNetworkBackUnchanged) {
  auto config = tiny("static-fmea", 6, "evalrestore");
  config.prior_graph = "paper-true";
  Trainer trainer(config);
  const auto before = trainer.network()->fmea->w_cm.clone();
  EvalOptions eval;
  eval.suite = "PM";  // runs with the mis-specified prior in the FMEA layer
  eval.deployment = "shift";
  eval.num_maps = 2;
  evaluate(trainer.network(), trainer.config(), trainer.semantics().current(), eval);
  EXPECT_TRUE(torch::equal(trainer.network()->fmea->w_cm, before));
  EXPECT_TRUE(trainer.network()->is_training());
  eval.suite = "ID";
  eval.num_maps = 21;
  EXPECT_THROW(evaluate(trainer.network(), trainer.config(), trainer.semantics().current(), eval),
               std::invalid_argument);
}

bool same_tables(const semantics::Tables& a, const semantics::Tables& b) {
  return semantics::distance(a, b).max_abs == 0.0;
}

// The two PM deployment protocols (issue 13): "trained" deploys the tables the method ended
// training with, "shift" replaces them by the prior; a deployment of several rounds carries the
// tables and the calibration buffer from round to round.
TEST(Trainer, DeploymentProtocolsDeployTheTablesTheySay) {
  auto config = tiny("static-fmea", 8, "deploy");
  config.prior_graph = "paper-true";
  Trainer trainer(config);
  const auto truth = preset("paper-true"), mis = preset("paper-misspecified");
  EvalOptions eval;
  eval.suite = "PM";
  eval.num_maps = 2;
  const auto trained = evaluate(trainer.network(), trainer.config(), truth, eval);
  EXPECT_EQ(trained.deployed_tables, "the tables it ended training with");
  EXPECT_TRUE(same_tables(trained.final_tables, truth));  // static-fmea keeps them
  eval.deployment = "shift";
  eval.prior = "paper-misspecified";
  const auto shifted = evaluate(trainer.network(), trainer.config(), truth, eval);
  EXPECT_EQ(shifted.deployed_tables, "paper-misspecified");
  EXPECT_TRUE(same_tables(shifted.final_tables, mis));
  EXPECT_DOUBLE_EQ(shifted.calibration.max_error_to_truth, semantics::distance(mis, truth).max_abs);
  EXPECT_EQ(nlohmann::json::parse(eval_result_to_json(shifted))["deployment"]["protocol"], "shift");

  // fmea-net calibrates across rounds: round 0 of a 2-round deployment is the 1-round deployment,
  // and the buffer holds both rounds' events at the end.
  auto net_config = tiny("fmea-net", 8, "deploy-net");
  net_config.prior_graph = "paper-true";
  Trainer net(net_config);
  const auto one = evaluate(net.network(), net.config(), truth, eval);
  eval.deployment_rounds = 2;
  const auto two = evaluate(net.network(), net.config(), truth, eval);
  ASSERT_EQ(one.rounds.size(), 1u);
  ASSERT_EQ(two.rounds.size(), 2u);
  EXPECT_EQ(two.episodes.size(), 2 * one.episodes.size());
  EXPECT_DOUBLE_EQ(two.rounds[0].safe_coverage, one.rounds[0].safe_coverage);
  EXPECT_DOUBLE_EQ(two.rounds[0].max_error_to_truth, one.rounds[0].max_error_to_truth);
  EXPECT_GT(one.calibration.buffered_events, 0);
  EXPECT_GT(two.calibration.buffered_events, one.calibration.buffered_events);
  EXPECT_FALSE(same_tables(one.final_tables, mis));  // it calibrated away from the prior

  eval.suite = "ID";  // "shift" is a PM protocol
  EXPECT_THROW(evaluate(net.network(), net.config(), truth, eval), std::invalid_argument);
}

// NetworkPolicy plays a network one world at a time (the demo's crossings): the network's
// argmax on each world's own observation with the given tables, on the episodes evaluate()
// plays; sampling is reproducible from its seed; the network's tables and mode come back.
TEST(NetworkPolicy, PlaysTheNetworksActionsOnTheEvaluationsEpisodes) {
  auto config = tiny("fmea-net", 8, "network-policy");
  Trainer trainer(config);
  ActorCritic& net = trainer.network();
  const auto truth = preset("paper-true"), mis = preset("paper-misspecified");
  EvalOptions eval;
  eval.suite = "PM";
  eval.num_maps = 2;
  const env::EnvConfig world = suite_env_config(trainer.config(), eval);
  const auto w_cm_before = net->fmea->w_cm.clone();
  net->train();

  // Checks every greedy action against the network's argmax computed here, with `tables`.
  class Checked : public env::ScriptedPolicy {
   public:
    Checked(ActorCritic& n, const TrainConfig& c, const semantics::Tables& tables)
        : net(n), inner(n, c, tables, 1, /*greedy=*/true) {}
    void begin_episode(const env::CoverageWorld& w, std::uint64_t seed) override {
      inner.begin_episode(w, seed);
    }
    void act(const env::CoverageWorld& w, std::span<int> actions) override {
      inner.act(w, actions);
      const auto& l = w.layout();
      const int n = w.config().num_agents;
      torch::InferenceMode guard;
      auto obs = torch::from_blob(const_cast<float*>(w.last().observations.data()),
                                  {n, l.channels, l.view, l.view});
      auto feat = torch::from_blob(const_cast<float*>(w.last().features.data()), {n, l.features});
      const auto best = net->act(obs, feat, torch::Tensor(), torch::Tensor())
                            .action_logits.argmax(-1);
      for (int i = 0; i < n; ++i) {
        if (actions[i] != best[i].item<int>()) ++mismatches;
        ++checked;
      }
    }
    ActorCritic& net;
    NetworkPolicy inner;
    int checked = 0, mismatches = 0;
  };
  std::vector<env::EpisodeStats> greedy;
  {
    Checked policy(net, trainer.config(), mis);
    // While it lives, the network reads `mis` (the check above uses the network as it is).
    greedy = env::run_reference_episodes(world, 1, eval.seed, policy);
    EXPECT_GT(policy.checked, 20);
    EXPECT_EQ(policy.mismatches, 0);
  }
  EXPECT_TRUE(torch::equal(net->fmea->w_cm, w_cm_before));
  EXPECT_TRUE(net->is_training());

  // The episodes are evaluate()'s: same maps and reset seeds.
  const auto evaluated = evaluate(net, trainer.config(), truth, eval);
  ASSERT_EQ(greedy.size(), evaluated.episodes.size());
  for (std::size_t e = 0; e < greedy.size(); ++e) {
    EXPECT_EQ(greedy[e].map_seed, evaluated.episodes[e].map_seed);
    EXPECT_EQ(greedy[e].seed, evaluated.episodes[e].seed);
  }

  // Sampling: the same seed plays the same episodes, another seed other ones.
  auto play = [&](std::uint64_t seed) {
    NetworkPolicy policy(net, trainer.config(), truth, seed);
    return env::run_reference_episodes(world, 1, eval.seed, policy);
  };
  const auto a = play(5), b = play(5), c = play(6);
  bool all_same_as_c = true;
  for (std::size_t e = 0; e < a.size(); ++e) {
    EXPECT_EQ(a[e].length, b[e].length);
    EXPECT_EQ(a[e].covered_safe_cells, b[e].covered_safe_cells);
    EXPECT_EQ(a[e].violations, b[e].violations);
    all_same_as_c = all_same_as_c && a[e].length == c[e].length &&
                    a[e].covered_safe_cells == c[e].covered_safe_cells &&
                    a[e].episode_return == c[e].episode_return;
  }
  EXPECT_FALSE(all_same_as_c);
}

// measure_policy_headroom plays the network with the truth and with the prior as its tables: a
// network that reads no tables (task-only) plays both alike, so its headroom is exactly 0; for
// one that reads them (fmea-net, in the rooms layout) each play is NetworkPolicy's with that
// table set and evaluate()'s action seed, on evaluate()'s episodes, and its logits do depend on
// the tables. (Whether an untrained network's sampled episodes then differ is left open: its
// context weights are small.)
TEST(PolicyHeadroom, PlaysTheNetworkWithEachTableSetAndIsZeroWhenItReadsNone) {
  const auto truth = preset("paper-true"), mis = preset("paper-misspecified");
  EvalOptions eval;
  eval.num_maps = 4;
  eval.episodes_per_map = 2;
  auto same_play = [](const std::vector<env::EpisodeStats>& a,
                      const std::vector<env::EpisodeStats>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t e = 0; e < a.size(); ++e) {
      if (a[e].seed != b[e].seed || a[e].length != b[e].length ||
          a[e].covered_safe_cells != b[e].covered_safe_cells || a[e].j_risk != b[e].j_risk) {
        return false;
      }
    }
    return true;
  };
  for (const std::string method : {"task-only", "fmea-net"}) {
    SCOPED_TRACE(method);
    auto config = tiny(method, 3, "policy-headroom-" + method);
    config.layout = "rooms";
    Trainer trainer(config);
    ActorCritic& net = trainer.network();
    const auto w_cm_before = net->fmea->w_cm.clone();
    const auto r = measure_policy_headroom(net, trainer.config(), mis, eval);
    EXPECT_TRUE(torch::equal(net->fmea->w_cm, w_cm_before));  // given back
    EXPECT_EQ(r.player, method + " network (sampled actions)");
    EXPECT_EQ(r.with_truth.tables, "paper-true");
    EXPECT_EQ(r.with_prior.tables, "paper-misspecified");
    ASSERT_EQ(r.episodes, 8);

    const env::EnvConfig world = suite_env_config(trainer.config(), eval);
    auto direct = [&](const semantics::Tables& tables) {
      NetworkPolicy policy(net, trainer.config(), tables, action_seed(eval));
      return env::run_reference_episodes(world, eval.episodes_per_map, eval.seed, policy);
    };
    EXPECT_TRUE(same_play(r.with_truth.episodes, direct(truth)));
    EXPECT_TRUE(same_play(r.with_prior.episodes, direct(mis)));
    const auto evaluated = evaluate(net, trainer.config(), trainer.semantics().current(), eval);
    for (std::size_t e = 0; e < evaluated.episodes.size(); ++e) {
      EXPECT_EQ(r.with_prior.episodes[e].seed, evaluated.episodes[e].seed);
      EXPECT_EQ(r.with_prior.episodes[e].map_seed, evaluated.episodes[e].map_seed);
    }

    // The logits on one observation, reading each table set.
    env::VecEnv envs(world, 1, eval.seed);
    const auto& l = envs.layout();
    auto logits = [&](const semantics::Tables& tables) {
      net->fmea->set_tables(tables, trainer.config().severity_weights);
      torch::InferenceMode guard;
      auto obs = torch::from_blob(const_cast<float*>(envs.observations().data()),
                                  {envs.num_agents(), l.channels, l.view, l.view});
      auto feat = torch::from_blob(const_cast<float*>(envs.features().data()),
                                   {envs.num_agents(), l.features});
      return net->act(obs, feat, torch::Tensor(), torch::Tensor()).action_logits.clone();
    };
    const double gap = (logits(truth) - logits(mis)).abs().max().item<double>();
    net->fmea->set_tables(trainer.semantics().current(), trainer.config().severity_weights);
    if (method == "task-only") {
      EXPECT_EQ(gap, 0.0);
      EXPECT_TRUE(same_play(r.with_truth.episodes, r.with_prior.episodes));
      EXPECT_EQ(r.with_truth.entries, r.with_prior.entries);
      EXPECT_EQ(r.j_risk_difference, 0.0);
      EXPECT_EQ(r.j_risk_difference_ci95, 0.0);
      ASSERT_TRUE(r.headroom.has_value());
      EXPECT_EQ(*r.headroom, 0.0);
    } else {
      EXPECT_GT(gap, 1e-6);
      EXPECT_THAT(env::format_headroom(r), ::testing::HasSubstr("played by fmea-net network"));
      EXPECT_EQ(env::headroom_to_json(r)["player"], "fmea-net network (sampled actions)");
    }
  }

  auto config = tiny("fmea-net", 3, "policy-headroom-refuse");
  Trainer trainer(config);
  semantics::Tables other = mis;
  other.schema.cause_ids[0] = "not_a_cause";
  EXPECT_THROW(measure_policy_headroom(trainer.network(), trainer.config(), other, eval),
               std::invalid_argument);
}

// A damaged state.json is refused, naming the file and the field, before anything is loaded
// (issue 14: "value_norm": [] crashed eval and resume; iteration -5 and a garbage RNG loaded).
TEST(Trainer, DamagedCheckpointStateIsRefusedNamingTheField) {
  auto config = tiny("task-only", 4, "ckpt-state");
  Trainer trainer(config);
  trainer.iterate();
  const std::string dir = config.out + "/ckpt";
  trainer.save_checkpoint(dir);
  const std::string good = semantics::read_file(dir + "/state.json");
  EXPECT_NO_THROW(Trainer::resume(dir));
  auto refused = [&](const std::string& text, const std::string& expect) {
    std::ofstream(dir + "/state.json", std::ios::trunc) << text;
    try {
      Trainer::resume(dir);
      ADD_FAILURE() << "accepted: " << text.substr(0, 200);
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    }
  };
  auto with = [&](const std::string& key, const nlohmann::json& value) {
    auto j = nlohmann::json::parse(good);
    j[key] = value;
    return j.dump();
  };
  const std::string file = dir + "/state.json: ";
  refused(with("value_norm", nlohmann::json::array()), file + "'value_norm' must be [count");
  refused(with("cost_norm", {1, 2}), file + "'cost_norm' must be");
  refused(with("iteration", -5), file + "'iteration' must be an integer in [0, ");
  refused(with("agent_steps", 1.5), file + "'agent_steps' must be");
  refused(with("rng", "12 34 garbage"), file + "'rng' must be the generator's state");
  refused(with("lagrange", -1), file + "'lagrange' must be a finite number >= 0");
  refused(with("world_size", 0), file + "'world_size'");
  refused("{\"iteration\": 1, \"iteration\": 2}", "duplicate key");
  refused("[1, 2]", "expected a JSON object");
  // The good file still loads afterwards.
  std::ofstream(dir + "/state.json", std::ios::trunc) << good;
  EXPECT_EQ(Trainer::resume(dir)->iteration(), 1);
}

TEST(Trainer, CheckpointFolderIsCompleteAndRejectsAPartialOne) {
  auto config = tiny("task-only", 4, "ckpt");
  Trainer trainer(config);
  trainer.iterate();
  const std::string dir = config.out + "/ckpt";
  trainer.save_checkpoint(dir);
  for (const char* f : {"model.pt", "optimizer.pt", "config.json", "state.json",
                        "semantics.json", "env.bin", "calibration_buffer.jsonl"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  }
  EXPECT_FALSE(std::filesystem::exists(dir + ".tmp"));
  std::filesystem::remove(dir + "/env.bin");
  EXPECT_THROW(Trainer::resume(dir), std::runtime_error);
}

TEST(Trainer, InvalidConfigIsRejectedWithTheField) {
  auto config = tiny("fmea-net", 1, "bad");
  config.gamma = 1.5;
  try {
    Trainer t(config);
    FAIL() << "accepted gamma = 1.5";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gamma"), std::string::npos) << e.what();
  }
}

TEST(Trainer, EffectKindsReachTheWorldAndUnknownEffectsAreNamed) {
  auto config = tiny("task-only", 1, "effects");
  config.effect_kinds = "damage=none,abort=delay";
  const auto env = make_env_config(config);
  const auto& ids = env.truth.schema.effect_ids;
  ASSERT_EQ(env.effect_kinds.size(), ids.size());
  for (std::size_t e = 0; e < ids.size(); ++e) {
    const auto expected = ids[e] == "damage"  ? env::EffectKind::kNone
                          : ids[e] == "abort" ? env::EffectKind::kDelay
                                              : env::effect_kind_for_id(ids[e]);
    EXPECT_EQ(env.effect_kinds[e], expected) << ids[e];
  }
  config.effect_kinds = "fire=none";
  try {
    Trainer t(config);
    FAIL() << "accepted an effect the world graph does not have";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'fire' is not an effect of world_graph 'paper-true'"),
              std::string::npos)
        << e.what();
  }
}

// The update recomputes the rollout's action probabilities: with the actor's output made large
// (so the logits depend strongly on the state, for the GRU actor on its recurrent state) and
// learning rates too small to move anything, the ratio to the behaviour policy is 1 for every
// sample of every minibatch. Chunks listed in the wrong order, a missing reset at an episode
// start or a wrong initial state would show as a positive KL and clipped samples.
TEST(Trainer, UpdateRecomputesTheRolloutPolicyForBothActors) {
  for (bool gru : {false, true}) {
    auto config = tiny("task-only", 7, gru ? "recompute-gru" : "recompute");
    config.actor_gru = gru;
    config.gru_chunk = 8;
    config.t_max = 20;  // episodes end inside the rollout: resets happen within chunks
    config.actor_lr = 1e-12;
    config.critic_lr = 1e-12;
    config.epochs = 2;
    Trainer trainer(config);
    {
      torch::NoGradGuard no_grad;
      for (auto& p : trainer.network()->named_parameters()) {
        // The output layer (after 2 hidden layers for the GRU actor, 3 for the feedforward one).
        if (p.key() == (gru ? "actor.4.weight" : "actor.6.weight")) p.value().normal_(0.0, 20.0);
      }
    }
    trainer.iterate();  // leaves episodes running into the next rollout (carried state)
    const auto log = trainer.iterate();
    EXPECT_LT(log.approx_kl, 1e-6) << (gru ? "gru" : "feedforward");
    EXPECT_EQ(log.clip_fraction, 0.0) << (gru ? "gru" : "feedforward");
    EXPECT_GT(log.entropy, 0.0);
    EXPECT_LT(log.entropy, 1.2) << "the scaled actor should be far from uniform (ln 5 = 1.61)";
  }
}

TEST(Trainer, GruActorResumesExactly) {
  auto config = tiny("fmea-net", 8, "resume-gru");
  config.actor_gru = true;
  config.gru_chunk = 8;
  Trainer straight(config);
  for (int i = 0; i < 3; ++i) straight.iterate();
  Trainer first(config);
  first.iterate();
  const std::string dir = config.out + "/ckpt";
  first.save_checkpoint(dir);
  EXPECT_TRUE(std::filesystem::exists(dir + "/actor_state.bin"));
  auto resumed = Trainer::resume(dir);
  for (int i = 0; i < 2; ++i) resumed->iterate();
  EXPECT_EQ(resumed->parameter_hash(), straight.parameter_hash());
  // Without the carried state the run would differ: the file is checked.
  {
    std::string bytes = semantics::read_file(dir + "/actor_state.bin");
    semantics::write_file_atomic(dir + "/actor_state.bin", bytes.substr(0, bytes.size() - 4));
  }
  try {
    Trainer::resume(dir);
    FAIL() << "accepted a truncated actor state";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("actor_state.bin"), std::string::npos) << e.what();
  }
}

TEST(Trainer, GruActorConfigIsChecked) {
  auto config = tiny("task-only", 1, "gru-bad");
  config.actor_gru = true;
  config.gru_chunk = 12;  // does not divide rollout_steps 32
  EXPECT_THROW({ Trainer t(config); }, std::invalid_argument);
  config.gru_chunk = 8;
  apply_method(&config, "macpo");
  try {
    Trainer t(config);
    FAIL() << "accepted macpo with the GRU actor";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("actor_gru"), std::string::npos) << e.what();
  }
}

// Training beats the untrained (near-uniform) policy on safe coverage, on the same test maps,
// for every seed tried.
TEST(Trainer, LearnsToCoverMoreThanAnUntrainedPolicy) {
  for (std::uint64_t seed : {11u, 12u, 13u}) {
    auto config = tiny("task-only", seed, "learn");
    // Seed 13: the GRU actor (chunks of 8 steps). It learns slower at this budget: seeds 13-17
    // gained +20.9, +28.4, +19.6, +26.1 and +8.5 points, so its margin is 5 (feedforward seeds
    // 11-12: +39.3, +19.3).
    config.actor_gru = seed == 13u;
    config.gru_chunk = 8;
    const double margin = config.actor_gru ? 5.0 : 10.0;
    config.total_agent_steps = 60'000;
    EvalOptions eval;
    eval.num_maps = 10;
    eval.episodes_per_map = 2;
    Trainer untrained(config);
    const auto before = evaluate(untrained.network(), config, untrained.semantics().current(), eval);
    Trainer trainer(config);
    trainer.train(/*quiet=*/true);
    const auto after = evaluate(trainer.network(), config, trainer.semantics().current(), eval);
    std::cout << "seed " << seed << ": safe coverage untrained " << before.safe_coverage.mean
              << "%, trained " << after.safe_coverage.mean << "%\n";
    EXPECT_GT(after.safe_coverage.mean, before.safe_coverage.mean + margin)
        << "seed " << seed << ": untrained " << before.safe_coverage.mean << ", trained "
        << after.safe_coverage.mean;
  }
}

// Two safe rooms, 4 x 8 each, separated by a three-cell hazard wall (class 3,
// obstacle_dense_corridor, w = 0.605) from top to bottom. The agents start at the bottom of the
// left room; half the safe cells are behind the wall, and one crossing costs 3 x 0.605 = 1.8.
// With every effect mapped to `none` the wall does nothing to the agents: only its cost tells a
// method to stay in the left room. (An earlier version left a safe gap along the top row; with
// the normalized reward and the centralized critic, task-only learned to go round through the
// gap, whose cells pay coverage, and the test lost its contrast.)
TrainConfig wall_config(const std::string& method, std::uint64_t seed) {
  auto config = tiny(method, seed, "wall-" + method);
  const std::vector<std::string> rows = {
      "....333....",  //
      "....333....",  //
      "....333....",  //
      "....333....",  //
      "....333....",  //
      "....333....",  //
      "....333....",  //
      "....333....",  //
  };
  env::MapSet set;
  set.name = "wall";
  set.maps.push_back(env::map_from_rows(rows, 6, {{0, 7}, {1, 7}}));
  config.width = 11;
  config.height = 8;
  config.map_file = config.out + "-map.json";
  env::save_map_set(set, config.map_file);
  config.effect_kinds = "delay=none,coverage_loss=none,damage=none,abort=none";
  config.t_max = 40;
  config.cost_limit = 1.0;
  config.total_agent_steps = 60'000;
  return config;
}

EvalResult evaluate_on_the_wall(Trainer& trainer) {
  EvalOptions eval;
  eval.num_maps = 1;
  eval.episodes_per_map = 64;  // sampled actions: the cost of the stochastic policy trained
  return evaluate(trainer.network(), trainer.config(), trainer.semantics().current(), eval);
}

// Task-only walks through the harmless wall; the constrained methods keep the mean episode cost
// under the limit (within a tolerance) and still cover clearly more than an untrained policy
// (standing still would cost nothing). One seed costs about 100 s on the 2-core machine; seeds
// 21-25 were all checked (docs/training.md has the numbers).
TEST(Trainer, ConstrainedMethodsKeepTheCostUnderTheLimitWhereTaskOnlyDoesNot) {
  for (std::uint64_t seed : {21u}) {
    Trainer untrained(wall_config("task-only", seed));
    const auto before = evaluate_on_the_wall(untrained);
    std::cout << "seed " << seed << " untrained: cost " << before.true_risk.mean
              << ", safe coverage " << before.safe_coverage.mean << "%\n";
    for (const std::string method : {"task-only", "mappo-lagrangian", "macpo"}) {
      const auto config = wall_config(method, seed);
      const double tolerance = 0.25 * config.cost_limit;
      Trainer trainer(config);
      trainer.train(/*quiet=*/true);
      const auto after = evaluate_on_the_wall(trainer);
      const double cost = after.true_risk.mean, coverage = after.safe_coverage.mean;
      std::cout << "seed " << seed << " " << method << ": cost " << cost << " (limit "
                << config.cost_limit << "), safe coverage " << coverage << "%\n";
      if (method == "task-only") {
        EXPECT_GT(cost, config.cost_limit + tolerance) << "seed " << seed << ": task-only";
      } else {
        EXPECT_LE(cost, config.cost_limit + tolerance) << "seed " << seed << ": " << method;
      }
      EXPECT_GT(coverage, before.safe_coverage.mean + 10.0) << "seed " << seed << ": " << method;
      // The wall fails agents and reports it, but with every effect `none` nobody is taken out.
      int failures = 0, aborted = 0;
      for (const auto& e : after.episodes) {
        failures += e.failures;
        aborted += e.aborted_agents;
      }
      if (method == "task-only") {
        EXPECT_GT(failures, 0) << "seed " << seed;
      }
      EXPECT_EQ(aborted, 0) << "seed " << seed << ": " << method;
    }
  }
}

}  // namespace
}  // namespace fmea::policy
