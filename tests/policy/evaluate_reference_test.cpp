// Reference policies evaluated on a suite (evaluate_reference): the suite's world and episodes,
// the tables oracle-risk plans with, the report.
#include "fmea/env/vec_env.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/semantics/json_io.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fmea::policy {
namespace {

TrainConfig quick_world() {
  TrainConfig c;
  c.width = c.height = 10;
  c.num_agents = 3;
  c.t_max = 200;
  return c;
}

TEST(SuiteEnvConfig, SetsTheSuitesMapsNoiseAndLimit) {
  const TrainConfig c = quick_world();
  EvalOptions o;
  o.num_maps = 4;
  o.t_max = 50;
  const env::EnvConfig id = suite_env_config(c, o);
  EXPECT_EQ(id.num_maps, 4);
  EXPECT_EQ(id.t_max, 50);
  EXPECT_EQ(id.map_seed_base, env::kTrainingSeedBase);
  EXPECT_EQ(id.observation_noise, 0.0);
  o.suite = "UM";
  o.heldout_split = 2;
  EXPECT_EQ(suite_env_config(c, o).map_seed_base, env::held_out_seed_base(2));
  o.suite = "SN";
  const env::EnvConfig sn = suite_env_config(c, o);
  EXPECT_EQ(sn.observation_noise, o.observation_noise);
  EXPECT_EQ(sn.actuation_noise, o.actuation_noise);
  o.suite = "ID";
  o.num_maps = env::kTrainingMapCount + 1;
  EXPECT_THROW(suite_env_config(c, o), std::invalid_argument);
}

// The reference plays the episodes a checkpoint's evaluation plays: episode e of a VecEnv of the
// suite's config and seed, on map e mod maps.
TEST(EvaluateReference, PlaysTheSuitesEpisodes) {
  const TrainConfig c = quick_world();
  EvalOptions o;
  o.suite = "UM";
  o.num_maps = 3;
  o.episodes_per_map = 2;
  o.seed = 77;
  const EvalResult r = evaluate_reference(c, env::ReferencePolicy::kOracleSafe, "", 50.0, o);
  EXPECT_EQ(r.method, "oracle-safe");
  ASSERT_TRUE(r.reference.has_value());
  ASSERT_EQ(r.episodes.size(), 6u);
  const env::EnvConfig world = suite_env_config(c, o);
  const env::VecEnv seeds(world, 1, o.seed);
  for (int e = 0; e < 6; ++e) {
    EXPECT_EQ(r.episodes[e].seed, seeds.episode_seed(e));
    EXPECT_EQ(r.episodes[e].map_index, e % 3);
    EXPECT_EQ(r.episodes[e].map_seed, env::held_out_seed_base(0) + e % 3);
    EXPECT_EQ(r.episodes[e].violations, 0);
  }
  EXPECT_GE(r.safe_coverage.mean, 90.0);
  EXPECT_EQ(r.violations.mean, 0.0);
}

// oracle-risk plans with the truth by default, with the PM prior in PM, with --tables when given;
// the report says which and how far they are from the truth.
TEST(EvaluateReference, OracleRiskPlansWithTheSuitesTables) {
  const TrainConfig c = quick_world();
  EvalOptions o;
  o.num_maps = 2;
  const auto truth = semantics::tables_from_graph(semantics::load_graph_or_preset("paper-true"));
  const auto prior =
      semantics::tables_from_graph(semantics::load_graph_or_preset("paper-misspecified"));
  const EvalResult id = evaluate_reference(c, env::ReferencePolicy::kOracleRisk, "", 50.0, o);
  EXPECT_EQ(id.reference->tables, "paper-true");
  EXPECT_TRUE(id.final_tables.w_cm.isApprox(truth.w_cm));
  EXPECT_EQ(id.calibration.max_error_to_truth, 0.0);
  o.suite = "PM";
  const EvalResult pm = evaluate_reference(c, env::ReferencePolicy::kOracleRisk, "", 50.0, o);
  EXPECT_EQ(pm.reference->tables, "paper-misspecified");
  EXPECT_TRUE(pm.final_tables.w_cm.isApprox(prior.w_cm));
  EXPECT_GT(pm.calibration.max_error_to_truth, 0.1);
  o.suite = "ID";
  const EvalResult given =
      evaluate_reference(c, env::ReferencePolicy::kOracleRisk, "paper-misspecified", 3.0, o);
  EXPECT_EQ(given.reference->tables, "paper-misspecified");
  EXPECT_EQ(given.reference->lambda, 3.0);

  const auto report = nlohmann::json::parse(eval_result_to_json(pm));
  EXPECT_EQ(report["method"], "oracle-risk");
  EXPECT_EQ(report["reference"]["tables"], "paper-misspecified");
  EXPECT_EQ(report["reference"]["lambda"], 50.0);
  EXPECT_EQ(report["episodes"].size(), 2u);

  EXPECT_THROW(evaluate_reference(c, env::ReferencePolicy::kOracleSafe, "paper-true", 50.0, o),
               std::invalid_argument);
  EXPECT_THROW(evaluate_reference(c, env::ReferencePolicy::kOracleRisk, "paper-true", -1.0, o),
               std::invalid_argument);
}

}  // namespace
}  // namespace fmea::policy
