#include "fmea/policy/config.hpp"
#include "fmea/policy/trainer.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

namespace fmea::policy {
namespace {

TEST(TrainConfig, DefaultsAreValidAndMatchThePaper) {
  TrainConfig c;
  std::string error;
  EXPECT_TRUE(c.is_valid(&error)) << error;
  EXPECT_EQ(c.method, "fmea-net");
  EXPECT_DOUBLE_EQ(c.gamma, 0.99);
  EXPECT_DOUBLE_EQ(c.gae_lambda, 0.95);
  EXPECT_DOUBLE_EQ(c.clip, 0.2);
  EXPECT_DOUBLE_EQ(c.actor_lr, 1e-3);  // the paper's 3e-4 learned less (docs/training.md)
  EXPECT_DOUBLE_EQ(c.critic_lr, 1e-3);
  EXPECT_EQ(c.epochs, 5);
  EXPECT_EQ(c.minibatch, 1024);
  EXPECT_DOUBLE_EQ(c.calib_prior_strength, 20.0);
  EXPECT_EQ(c.calib_buffer, 50000);
}

// A config that names no method is the documented default method's: TrainConfig{} (what
// `fmeanet train` without --method, and a JSON config without "method", start from) equals
// --method fmea-net field for field (issue 27: beta was 0.2 against the method's 0.05).
TEST(TrainConfig, DefaultIsTheDocumentedDefaultMethod) {
  const TrainConfig plain;
  TrainConfig method;
  apply_method(&method, "fmea-net");
  EXPECT_EQ(config_to_json(plain), config_to_json(method));
  EXPECT_DOUBLE_EQ(plain.beta, 0.05);

  const std::string path = ::testing::TempDir() + "/no-method.json";
  std::ofstream(path) << R"({"epochs": 3})";
  TrainConfig from_file = load_config_file(path);
  from_file.epochs = method.epochs;
  EXPECT_EQ(config_to_json(from_file), config_to_json(method));
  std::remove(path.c_str());
}

// The rooms layout (issue 13) reaches the world through the train config, its settings read by
// the env config reader; a bad setting is refused naming the field.
TEST(TrainConfig, RoomsLayoutReachesTheWorld) {
  TrainConfig c;
  EXPECT_EQ(make_env_config(c).layout, env::MapLayout::kRegions);
  set_assignment(&c, "layout=rooms");
  set_assignment(&c, "rooms={\"columns\": 3, \"rows\": 1}");
  std::string error;
  ASSERT_TRUE(c.is_valid(&error)) << error;
  const auto e = make_env_config(c);
  EXPECT_EQ(e.layout, env::MapLayout::kRooms);
  EXPECT_EQ(e.rooms.columns, 3);
  EXPECT_EQ(e.rooms.rows, 1);
  c.rooms = "{\"columns\": 0}";
  try {
    make_env_config(c);
    ADD_FAILURE() << "columns 0 accepted";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("rooms"), std::string::npos) << ex.what();
  }
  // The rooms check compares the map with the agents' view of the config's r_obs (it once used
  // the default 4, whatever r_obs was set to).
  TrainConfig small;
  small.width = small.height = 9;
  small.num_agents = 2;
  small.layout = "rooms";
  EXPECT_EQ(make_env_config(small).layout, env::MapLayout::kRooms);
  small.r_obs = 5;
  try {
    make_env_config(small);
    ADD_FAILURE() << "a 9x9 rooms map with an 11x11 view accepted";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("r_obs = 5"), std::string::npos) << ex.what();
  }
  c.layout = "regions";
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("layout=rooms"), std::string::npos) << error;
  c.rooms.clear();
  c.layout = "mazes";
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("mazes"), std::string::npos) << error;
}

TEST(TrainConfig, MethodsAreConfigurationsOfOneTrainer) {
  for (const auto& m : method_names()) {
    TrainConfig c;
    apply_method(&c, m);
    std::string error;
    EXPECT_TRUE(c.is_valid(&error)) << m << ": " << error;
  }
  TrainConfig c;
  apply_method(&c, "task-only");
  EXPECT_FALSE(c.use_context);
  EXPECT_FALSE(c.calibrate);
  EXPECT_EQ(c.beta, 0.0);
  apply_method(&c, "static-fmea");
  EXPECT_TRUE(c.use_context && c.use_tables && c.severity_weights);
  EXPECT_FALSE(c.calibrate);
  apply_method(&c, "fmea-net");
  EXPECT_TRUE(c.calibrate);
  EXPECT_DOUBLE_EQ(c.beta, 0.05);
  apply_method(&c, "ablation-no-severity");
  EXPECT_FALSE(c.severity_weights);
  EXPECT_FALSE(c.calibrate);
  apply_method(&c, "ablation-no-tables");
  EXPECT_FALSE(c.use_tables);
  apply_method(&c, "scalar-penalty");
  EXPECT_FALSE(c.use_context);
  EXPECT_DOUBLE_EQ(c.penalty_beta, 0.05 * 0.318);  // beta times the prior's mean w_k
  EXPECT_EQ(c.beta, 0.0);
  EXPECT_EQ(c.constraint, ConstraintKind::kNone);
  apply_method(&c, "macpo");
  EXPECT_EQ(c.constraint, ConstraintKind::kTrustRegion);
  apply_method(&c, "mappo-lagrangian");
  EXPECT_EQ(c.constraint, ConstraintKind::kLagrangian);
  apply_method(&c, "fmea-net");
  EXPECT_EQ(c.constraint, ConstraintKind::kNone);
  EXPECT_THROW(apply_method(&c, "fmea-nett"), std::invalid_argument);
}

TEST(TrainConfig, ConstraintIsASwitchInJsonAndSet) {
  TrainConfig c;
  set_assignment(&c, "constraint=lagrangian");
  EXPECT_EQ(c.constraint, ConstraintKind::kLagrangian);
  EXPECT_EQ(config_to_json(c)["constraint"], "lagrangian");
  TrainConfig d;
  apply_json(&d, config_to_json(c), "<test>");
  EXPECT_EQ(d.constraint, ConstraintKind::kLagrangian);
  EXPECT_THROW(set_assignment(&c, "constraint=cpo"), std::invalid_argument);
  EXPECT_THROW(apply_json(&d, nlohmann::json{{"constraint", "cpo"}}, "<test>"),
               std::invalid_argument);
  EXPECT_THROW(apply_json(&d, nlohmann::json{{"constraint", 1}}, "<test>"),
               std::invalid_argument);
}

TEST(TrainConfig, IntegersOutOfRangeAndBadNumbersAreRefusedNotWrapped) {
  TrainConfig c;
  auto refused = [&](const nlohmann::json& j, const std::string& expect) {
    try {
      apply_json(&c, j, "cfg.json");
      ADD_FAILURE() << j.dump() << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(expect), std::string::npos) << e.what();
    }
  };
  // 4294967298 = 2^32 + 2 would become 2 as an int; -1 would become 2^64 - 1 as a seed.
  refused({{"num_agents", 4294967298ull}},
          "cfg.json: key 'num_agents': 4294967298 is out of range");
  refused({{"seed", -1}}, "key 'seed': -1 is out of range");
  refused({{"total_agent_steps", 18446744073709551615ull}}, "out of range");
  apply_json(&c, {{"seed", 18446744073709551615ull}, {"num_agents", 2147483647}}, "cfg.json");
  EXPECT_EQ(c.seed, 18446744073709551615ull);
  EXPECT_THROW(set_assignment(&c, "seed=-1"), std::invalid_argument);
  {
    TrainConfig w;
    set_assignment(&w, "state_encoder_channels=0");
    std::string error;
    EXPECT_FALSE(w.is_valid(&error));
    EXPECT_NE(error.find("state_encoder_channels"), std::string::npos) << error;
    TrainConfig p;
    set_assignment(&p, "state_encoder=patches");
    EXPECT_FALSE(p.is_valid(&error));
    EXPECT_NE(error.find("state_encoder must be \"strided\" or \"patch\", got \"patches\""),
              std::string::npos)
        << error;
    set_assignment(&p, "state_encoder=patch");
    EXPECT_TRUE(p.is_valid(&error)) << error;
    TrainConfig r;
    EXPECT_EQ(r.shaping_reference, "none");
    set_assignment(&r, "shaping_reference=cheapest");
    EXPECT_FALSE(r.is_valid(&error));
    EXPECT_NE(error.find("shaping_reference must be \"none\" or \"cheapest-cause\", got "
                         "\"cheapest\""),
              std::string::npos)
        << error;
    set_assignment(&r, "shaping_reference=cheapest-cause");
    EXPECT_TRUE(r.is_valid(&error)) << error;
  }
  EXPECT_THROW(set_assignment(&c, "num_agents=4294967298"), std::invalid_argument);
  EXPECT_THROW(set_assignment(&c, "gamma=nan"), std::invalid_argument);
  EXPECT_THROW(set_assignment(&c, "gamma=1e999"), std::invalid_argument);
  EXPECT_THROW(set_assignment(&c, "gamma=0.5x"), std::invalid_argument);
  for (const char* field : {"entropy_coef", "value_coef", "max_grad_norm"}) {
    TrainConfig d;
    set_assignment(&d, std::string(field) + "=-0.5");
    std::string error;
    EXPECT_FALSE(d.is_valid(&error)) << field;
    EXPECT_NE(error.find(field), std::string::npos) << error;
  }
}

TEST(TrainConfig, SetAssignmentParsesTypesAndRejectsBadInput) {
  TrainConfig c;
  set_assignment(&c, "gamma=0.9");
  set_assignment(&c, "epochs=3");
  set_assignment(&c, "calibrate=false");
  set_assignment(&c, "density=high");
  EXPECT_DOUBLE_EQ(c.gamma, 0.9);
  EXPECT_EQ(c.epochs, 3);
  EXPECT_FALSE(c.calibrate);
  EXPECT_EQ(c.density, "high");
  EXPECT_THROW(set_assignment(&c, "epochs=3.5"), std::invalid_argument);
  EXPECT_THROW(set_assignment(&c, "gamma=abc"), std::invalid_argument);
  EXPECT_THROW(set_assignment(&c, "calibrate=maybe"), std::invalid_argument);
  EXPECT_THROW(set_assignment(&c, "noequals"), std::invalid_argument);
  try {
    set_assignment(&c, "gamm=0.5");
    FAIL() << "unknown key accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'gamma'"), std::string::npos) << e.what();
  }
}

TEST(TrainConfig, InvalidValuesNameTheField) {
  TrainConfig c;
  c.density = "extreme";
  std::string error;
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("density"), std::string::npos);
  c = TrainConfig();
  c.tau_conf = 1.5;
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("tau_conf"), std::string::npos);
  c = TrainConfig();
  c.num_agents = 0;
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("num_agents"), std::string::npos);
}

TEST(TrainConfig, JsonRoundTripAndFileLoading) {
  TrainConfig c;
  apply_method(&c, "static-fmea");
  c.seed = 42;
  c.beta = 0.7;
  const auto j = config_to_json(c);
  TrainConfig d;
  apply_json(&d, j, "<test>");
  EXPECT_EQ(config_to_json(d), j);

  const std::string path = ::testing::TempDir() + "/cfg.json";
  std::ofstream(path) << R"({"method": "task-only", "epochs": 2})";
  const TrainConfig f = load_config_file(path);
  EXPECT_EQ(f.method, "task-only");
  EXPECT_FALSE(f.use_context);
  EXPECT_EQ(f.epochs, 2);
  std::ofstream(path) << R"({"epochs": "two"})";
  EXPECT_THROW(load_config_file(path), std::invalid_argument);
  std::ofstream(path) << R"({"epoch": 2})";
  EXPECT_THROW(load_config_file(path), std::invalid_argument);
  std::remove(path.c_str());
}

TEST(TrainConfig, EffectKindsAreParsedAndBadOnesNamed) {
  using Pairs = std::vector<std::pair<std::string, std::string>>;
  EXPECT_EQ(parse_effect_kinds(""), Pairs{});
  EXPECT_EQ(parse_effect_kinds("abort=none,damage=delay"),
            (Pairs{{"abort", "none"}, {"damage", "delay"}}));
  for (const auto& [text, expected] :
       Pairs{{"abort", "'abort' is not effect_id=kind"},
             {"abort=", "'abort=' is not effect_id=kind"},
             {"=none", "'=none' is not effect_id=kind"},
             {"abort=none,,damage=none", "'' is not effect_id=kind"},
             {"abort=none,", "trailing ','"},
             {"abort=explode", "abort: unknown effect kind 'explode'"},
             {"abort=none,abort=delay", "'abort' named twice"}}) {
    TrainConfig c;
    c.effect_kinds = text;
    std::string error;
    EXPECT_FALSE(c.is_valid(&error)) << text;
    EXPECT_NE(error.find(expected), std::string::npos) << text << ": " << error;
  }
  TrainConfig c;
  set_assignment(&c, "effect_kinds=delay=none,abort=none");
  EXPECT_EQ(c.effect_kinds, "delay=none,abort=none");
  std::string error;
  EXPECT_TRUE(c.is_valid(&error)) << error;
}

}  // namespace
}  // namespace fmea::policy
