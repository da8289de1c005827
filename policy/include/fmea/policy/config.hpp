// TrainConfig: the one flat, logged hyperparameter struct of the trainer.
//
// Every field has a default, a name (the JSON key and the `--set key=value` key) and a help line
// in the field table (`config_fields()`). Values are applied in this order:
//   defaults -> method (`apply_method`) -> JSON config file -> --set key=value
// and checked once by `is_valid()` before a run starts.
//
// Methods are configurations of one trainer, not copies of it (section IV-C and Table IX):
//   task-only           MAPPO on the coverage reward; no safety context, no shaping
//   scalar-penalty      reward minus `penalty_beta` per violation; no semantics
//   static-fmea         safety context and shaping r - beta * rho from the fixed prior tables
//   fmea-net            the same, with the tables calibrated online from diagnostic events
//   ablation-no-tables  cause belief only as context, shaping by P(hazard); no tables
//   ablation-no-severity  tables, severities replaced by 1 (rho = P(failure)), no calibration
//   macpo               constrained MAPPO with a cost critic and CPO-style trust region
//   mappo-lagrangian    constrained MAPPO with a learned Lagrange multiplier
// This header does not depend on LibTorch.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <nlohmann/json_fwd.hpp>

namespace fmea::policy {

// What a constrained baseline adds to MAPPO; set by the method (apply_method), read by the
// trainer. In JSON and --set: "none", "lagrangian" or "trust-region".
enum class ConstraintKind {
  kNone,         // the reward alone (every unconstrained method)
  kLagrangian,   // mappo-lagrangian: a cost critic; advantage A_r - lambda A_c, lambda learned
  kTrustRegion,  // macpo: a cost critic; per-agent actor heads moved by a CPO trust-region step
};
const char* constraint_name(ConstraintKind kind);
// Throws std::invalid_argument naming the text and the known kinds.
ConstraintKind parse_constraint(const std::string& text);

// The shaping weight beta of the methods that shape (static-fmea, fmea-net and the table
// ablations; apply_method says why 0.05 and not the paper's 0.2).
inline constexpr double kDefaultBeta = 0.05;

// A default-constructed TrainConfig is the documented default method's configuration
// (apply_method(&c, "fmea-net") changes nothing in it): a config without "method" trains fmea-net
// as `--method fmea-net` does.
struct TrainConfig {
  // --- method and run
  std::string method = "fmea-net";
  std::uint64_t seed = 1;
  std::int64_t total_agent_steps = 2'000'000;  // agent-steps collected over the run
  std::string out = "runs/default";
  int threads = 2;           // LibTorch intra-op threads
  int log_every = 1;         // iterations between log lines
  int checkpoint_every = 10; // iterations between checkpoints (0 = only at the end)

  // --- world (fmea::env)
  int width = 20;
  int height = 20;
  int num_agents = 5;
  std::string density = "medium";  // low, medium, high
  // Map layout (docs/env.md): "regions" (hazard regions, every safe cell reachable through safe
  // cells) or "rooms" (safe rooms behind hazard bands, crossed through doorways of different
  // causes); `rooms` is the rooms layout's settings as a JSON object, the env config's "rooms"
  // (docs/formats.md), "" = its defaults. The rooms' doorway ranking is against world_graph.
  std::string layout = "regions";
  std::string rooms = "";
  int t_max = 2500;
  double coverage_threshold = 0.90;
  std::string world_graph = "paper-true";         // the world's true semantics (file or preset)
  std::string prior_graph = "paper-misspecified"; // the expert prior given to the method
  double observation_noise = 0.0;
  double actuation_noise = 0.0;
  int r_obs = 4;              // local view (2 r_obs + 1)^2
  int r_com = 5;              // teammates within this distance appear in the features
  // Each agent also sees where the nearest cell the team has still to visit is (EnvConfig;
  // docs/training.md: on 20x20 it cut the steps to 90% coverage about threefold).
  bool frontier_features = true;
  // Task reward = newly covered safe cells / |G_safe| (an episode's return is its coverage), so
  // the shaping terms below have one scale on every map size; false: the raw cell count.
  bool normalize_reward = true;
  std::string map_file = "";  // a map-set JSON (docs/formats.md) instead of generated maps
  // What effects of world_graph do to an agent, as "effect_id=kind,effect_id=kind" with kind one
  // of none, delay, coverage_loss, damage, abort (docs/env.md); effects not named keep the kind
  // their id gives. "delay=none,coverage_loss=none,damage=none,abort=none" makes hazards harmless
  // to the dynamics while they still cost their true risk w_k and still report events.
  std::string effect_kinds = "";

  // --- rollout
  int num_envs = 16;       // worlds stepped together
  int rollout_steps = 128; // steps per world per iteration

  // --- MAPPO (section IV-B)
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double clip = 0.2;
  double value_clip = 0.2;
  double entropy_coef = 0.01;
  double value_coef = 0.5;
  double max_grad_norm = 0.5;
  // The paper's is 3e-4; 1e-3 covered more at equal or fewer violations on the quick setting over
  // 5 seeds (docs/training.md), and every 20x20 measurement of the learner used it.
  double actor_lr = 1e-3;
  double critic_lr = 1e-3;
  int epochs = 5;
  int minibatch = 1024;
  bool normalize_advantages = true;
  bool value_normalization = true;
  int hidden = 128;       // width of actor/critic layers
  // Recurrent actor (section IV-B's optional GRU of `hidden` units): trained on chunks of
  // gru_chunk consecutive steps per world (which must divide rollout_steps), each chunk starting
  // from the state the rollout had there. Not with macpo (its per-agent heads are feedforward).
  bool actor_gru = false;
  int gru_chunk = 16;
  // The learner (docs/training.md, "What moved the curve"): the 3x3 centre of the view beside the
  // CNN's output, and critics on the global state (false: the pooled local encodings).
  bool view_centre = true;
  bool centralized_critic = true;
  // Output channels of the centralized critic's first state convolution.
  int state_encoder_channels = 32;
  // "patch" (one 4x4 convolution on 4x4 patches, NetworkShape::patch_state_encoder) or "strided"
  // (two 3x3 stride-2 convolutions, the form before session 9; slower, learned no better).
  std::string state_encoder = "patch";

  // --- FMEA safety context (section III-A), set by the method
  bool use_context = true;       // condition actor and critic on the safety context
  bool use_tables = true;        // propagate through w_cm, w_me (false: cause belief only)
  bool severity_weights = true;  // false: severities replaced by 1
  bool calibrate = true;         // online calibration of the tables from events
  bool per_target_belief = true; // one cause belief per action target (else own cell only)
  bool context_grad = false;     // let the policy loss flow into the cause head
  double beta = kDefaultBeta;    // shaping r - beta * rho (alpha_risk in the paper)
  // What the shaping charges: "none", the paper's beta * rho; "cheapest-cause", beta times rho's
  // excess over the cheapest cause's risk under the tables in use (rho - min_c w_c * P(hazard)),
  // so that the tables price which hazard a move enters and not whether it enters one.
  std::string shaping_reference = "none";
  double penalty_beta = 0.0;     // scalar-penalty: reward minus this per violation
  // Agent-steps over which both shaping weights (beta and penalty_beta) ramp linearly from 0 to
  // their value, a curriculum: early on hazards cost only their consequences in the world, so the
  // team can learn that crossings open rooms before the shaping prices them. 0: the full weights
  // from the first step. Applies to every method alike (task-only, MACPO and MAPPO-Lagrangian
  // have no shaping to ramp).
  std::int64_t shaping_warmup = 0;
  double cause_loss_coef = 1.0;  // weight of the cause-belief cross-entropy

  // --- online calibration (fmea::solvers)
  // Anchoring in pseudo-events per row; with lambda_kl > 0 the paper's mean-normalized form
  // (prior strength = lambda_kl * events in the buffer) is used instead. The paper's 0.05 with a
  // full 50,000-event buffer anchors with 2,500 pseudo-events per row: strong enough to keep the
  // tables measurably short of the truth, so the default is the per-row form.
  double calib_prior_strength = 20.0;
  double lambda_kl = 0.0;
  double tau_conf = 0.5;
  double calib_max_step = 0.02;  // largest change of any entry per calibration call
  int calib_buffer = 50'000;     // replay buffer of events

  // --- constrained baselines (macpo, mappo-lagrangian)
  ConstraintKind constraint = ConstraintKind::kNone;  // set by the method
  double cost_limit = 2.0;  // delta: mean team cost (J_risk) per episode the constrained methods allow
  double cost_gamma = 0.99;
  double lagrange_lr = 0.05;
  double lagrange_init = 0.0;
  double kl_threshold = 0.01;
  int cg_iters = 10;
  double cg_damping = 0.1;
  int line_search_steps = 10;
  double line_search_fraction = 0.5;

  // False with *error naming the field, its value and what is expected.
  bool is_valid(std::string* error) const;
};

// The (effect id, kind) pairs of TrainConfig::effect_kinds, in order. Throws
// std::invalid_argument naming the entry that is not "id=kind" with a known kind, or an id named
// twice. Whether the ids are effects of world_graph is checked when the world is built.
std::vector<std::pair<std::string, std::string>> parse_effect_kinds(const std::string& text);

// The methods accepted by `apply_method` / --method.
const std::vector<std::string>& method_names();

// Sets the method's switches (use_context, use_tables, severity_weights, calibrate, beta,
// penalty_beta, constraint). Throws std::invalid_argument for an unknown method, naming the known ones.
void apply_method(TrainConfig* config, const std::string& method);

// One row of the field table.
struct ConfigField {
  std::string name;
  std::variant<int TrainConfig::*, std::int64_t TrainConfig::*, std::uint64_t TrainConfig::*,
               double TrainConfig::*, bool TrainConfig::*, std::string TrainConfig::*,
               ConstraintKind TrainConfig::*>
      member;
};
const std::vector<ConfigField>& config_fields();

// Sets one field from text ("0.3", "true", "fmea-net"); throws std::invalid_argument naming the
// key and the expected type, or listing close keys for an unknown one.
void set_field(TrainConfig* config, const std::string& key, const std::string& value);
// Applies "key=value".
void set_assignment(TrainConfig* config, const std::string& assignment);

nlohmann::json config_to_json(const TrainConfig& config);
// Applies every key of a JSON object; unknown keys and wrong types throw std::invalid_argument
// naming `source` and the key.
void apply_json(TrainConfig* config, const nlohmann::json& object, const std::string& source);
// A config from a parsed JSON object: defaults -> its "method" (if any) -> its other keys.
TrainConfig config_from_json(const nlohmann::json& object, const std::string& source);
// Reads a config file strictly (semantics/strict_json.hpp; at most 1 MiB) and applies it as
// config_from_json does.
TrainConfig load_config_file(const std::string& path);

}  // namespace fmea::policy
