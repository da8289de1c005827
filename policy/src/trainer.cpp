// The trainer (trainer.hpp): construction, one iteration (collect -> update -> calibrate), the
// training loop. Collection is in rollout.cpp, the PPO update in ppo_update.cpp, MACPO's actor
// step in macpo_step.cpp, the run's folder (lock, logs) in run_log.cpp, checkpoints in
// checkpoint.cpp.
#include "fmea/policy/trainer.hpp"

#include "fmea/policy/rollout.hpp"
#include "fmea/semantics/folder_lock.hpp"
#include "fmea/semantics/json_io.hpp"
#include "clock.hpp"
#include "data_parallel.hpp"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace fmea::policy {
using internal::Clock;
using internal::seconds_since;

env::EnvConfig make_env_config(const TrainConfig& c) {
  env::EnvConfig e;
  e.width = c.width;
  e.height = c.height;
  e.num_agents = c.num_agents;
  e.t_max = c.t_max;
  e.coverage_threshold = c.coverage_threshold;
  e.density = env::parse_density(c.density);
  e.truth = semantics::tables_from_graph(semantics::load_graph_or_preset(c.world_graph));
  e.layout = env::parse_map_layout(c.layout);
  if (e.layout == env::MapLayout::kRooms) {
    // The env config reader checks the rooms settings (and ranks mismatch doorways against the
    // world's truth), naming the field.
    // With the view radius: the rooms check compares the map with the agents' view.
    const nlohmann::json world = {{"width", c.width}, {"height", c.height},
                                  {"num_agents", c.num_agents}, {"truth", c.world_graph},
                                  {"layout", c.layout}, {"r_obs", c.r_obs}, {"r_com", c.r_com}};
    std::string text = world.dump();
    if (!c.rooms.empty()) text.insert(text.size() - 1, ",\"rooms\":" + c.rooms);
    e.rooms = env::env_config_from_json(text, "train config field 'rooms'").rooms;
  }
  e.observation_noise = c.observation_noise;
  e.actuation_noise = c.actuation_noise;
  e.r_obs = c.r_obs;
  e.r_com = c.r_com;
  e.frontier_features = c.frontier_features;
  e.normalize_reward = c.normalize_reward;
  if (!c.map_file.empty()) {
    e.maps = std::make_shared<const env::MapSet>(env::load_map_set(c.map_file));
  }
  if (!c.effect_kinds.empty()) {
    e.effect_kinds = e.resolved_effect_kinds();
    for (const auto& [id, kind] : parse_effect_kinds(c.effect_kinds)) {
      const auto index = e.truth.schema.effect_index(id);
      if (!index) {
        std::string known;
        for (const auto& k : e.truth.schema.effect_ids) known += (known.empty() ? "" : ", ") + k;
        throw std::invalid_argument("effect_kinds: '" + id + "' is not an effect of world_graph '" +
                                    c.world_graph + "' (its effects: " + known + ")");
      }
      e.effect_kinds[static_cast<std::size_t>(*index)] = env::parse_effect_kind(kind);
    }
  }
  return e;
}

NetworkShape network_shape(const TrainConfig& c, const env::ObservationLayout& layout,
                           const semantics::Tables& prior) {
  NetworkShape s;
  s.view_channels = layout.channels;
  s.view_size = layout.view;
  s.agent_features = layout.features;
  s.num_causes = prior.num_causes();
  s.num_modes = prior.num_modes();
  s.num_effects = prior.num_effects();
  s.num_targets = c.per_target_belief ? env::kNumActions : 1;
  s.hidden = c.hidden;
  s.use_context = c.use_context;
  s.use_tables = c.use_tables;
  s.context_grad = c.context_grad;
  s.cost_critic = c.constraint != ConstraintKind::kNone;
  s.actor_gru = c.actor_gru;
  s.view_centre = c.view_centre;
  s.centralized_critic = c.centralized_critic;
  s.state_encoder_channels = c.state_encoder_channels;
  s.patch_state_encoder = c.state_encoder == "patch";
  s.state_channels = layout.state_channels;
  s.state_height = layout.height;
  s.state_width = layout.width;
  s.state_features = layout.state_features;
  if (c.constraint == ConstraintKind::kTrustRegion) {
    s.actor_heads = c.num_agents;
    s.detach_actor_input = true;
  }
  return s;
}

Trainer::Trainer(TrainConfig config, std::shared_ptr<Communicator> comm)
    : config_(std::move(config)),
      comm_(comm ? std::move(comm) : local_communicator()),
      rng_(config_.seed) {
  std::string error;
  if (!config_.is_valid(&error)) throw std::invalid_argument("invalid training config: " + error);
  if (comm_->size() > 1) internal::check_same_config(*comm_, config_to_json(config_));
  if (comm_->size() > 1 && config_.constraint == ConstraintKind::kTrustRegion) {
    throw std::invalid_argument("method macpo runs in one process only (its trust-region step is "
                                "not data parallel); got world size " +
                                std::to_string(comm_->size()));
  }
  torch::set_num_threads(config_.threads);
  torch::manual_seed(config_.seed);
  env_config_ = make_env_config(config_);
  env::VecEnvOptions env_options;
  env_options.shard = comm_->rank();
  env_options.num_shards = comm_->size();
  envs_ = std::make_unique<env::VecEnv>(env_config_, config_.num_envs, config_.seed * 7919 + 17,
                                        env_options);

  const semantics::Tables prior =
      semantics::tables_from_graph(semantics::load_graph_or_preset(config_.prior_graph));
  if (!prior.schema.same_nodes(env_config_.truth.schema)) {
    throw std::invalid_argument("prior_graph '" + config_.prior_graph +
                                "' has other causes, modes or effects (or another order) than "
                                "world_graph '" + config_.world_graph +
                                "': the world's hazard classes and diagnostics use the truth's");
  }
  semantics_ = SemanticsState(prior, env_config_.truth, config_);

  const auto& layout = envs_->layout();
  shape_ = network_shape(config_, layout, prior);
  net_ = ActorCritic(shape_);
  net_->fmea->set_tables(semantics_.current(), config_.severity_weights);
  // Every rank starts from rank 0's network (equal already, from the same seed; this makes it so).
  comm_->broadcast(net_->parameters());

  std::vector<torch::Tensor> actor_params, critic_params;
  const bool trust_region = config_.constraint == ConstraintKind::kTrustRegion;
  for (const auto& p : net_->named_parameters()) {
    const bool critic = p.key().rfind("critic", 0) == 0 || p.key().rfind("cost_critic", 0) == 0;
    // MACPO's actor heads move only by the trust-region step.
    if (trust_region && p.key().rfind("actor", 0) == 0) continue;
    (critic ? critic_params : actor_params).push_back(p.value());
  }
  optimizer_ = std::make_unique<FlatAdam>(
      std::vector<FlatAdam::Group>{{actor_params, config_.actor_lr},
                                   {critic_params, config_.critic_lr}});
  lagrange_ = config_.lagrange_init;
  rollout_ = std::make_unique<Rollout>();
  rollout_->allocate(config_.rollout_steps, config_.num_envs * config_.num_agents,
                     layout.observation_size(), layout.features, env::kNumActions,
                     config_.actor_gru ? config_.hidden : 0, config_.num_envs,
                     config_.centralized_critic ? layout.state_grid_size() : 0,
                     config_.centralized_critic ? layout.state_features : 0);
  gathered_events_ = std::make_unique<internal::RolloutEvents>();
  if (config_.actor_gru) {
    actor_state_ = torch::zeros({rollout_->K, config_.hidden});
    episode_start_.assign(static_cast<std::size_t>(rollout_->K), 1.0f);
  }
}

Trainer::~Trainer() = default;

IterationLog Trainer::iterate() {
  const auto start = Clock::now();
  const double comm_before = comm_->seconds_in_collectives();
  IterationLog log;
  net_->train();
  collect(&log);
  if (config_.constraint == ConstraintKind::kLagrangian && log.episodes > 0) {
    // Projected gradient ascent on the multiplier: lambda <- max(0, lambda + lr (J_c - delta)),
    // J_c the mean cost of the episodes that finished in this iteration.
    lagrange_ = std::max(0.0, lagrange_ + config_.lagrange_lr * (log.episode_cost -
                                                                 config_.cost_limit));
  }
  auto t = Clock::now();
  update(&log);
  log.time_update = seconds_since(t);
  t = Clock::now();
  observe_gathered_events();
  const CalibrationStep calib = semantics_.update();
  if (calib.changed) net_->fmea->set_tables(semantics_.current(), config_.severity_weights);
  log.time_calibration += seconds_since(t);
  log.calibration_kl = calib.kl_to_prior;
  log.calibration_max_change = calib.max_change_from_prior;
  log.calibration_truth_max_error = calib.max_error_to_truth;
  log.calibration_events = calib.buffered_events;
  ++iteration_;
  log.iteration = iteration_;
  log.agent_steps = agent_steps_;
  log.env_steps = agent_steps_ / config_.num_agents;
  log.time_comm = comm_->seconds_in_collectives() - comm_before;
  const double elapsed = seconds_since(start);
  log.agent_steps_per_second =
      elapsed > 0 ? static_cast<double>(rollout_->T) * rollout_->K * comm_->size() / elapsed : 0.0;
  return log;
}

void Trainer::set_total_agent_steps(std::int64_t total) {
  if (total <= 0) {
    throw std::invalid_argument("total agent-steps must be > 0, got " + std::to_string(total));
  }
  config_.total_agent_steps = total;
}

const Rollout& Trainer::last_rollout() const { return *rollout_; }

IterationLog Trainer::train(bool quiet) {
  const auto start = Clock::now();
  const std::int64_t start_steps = agent_steps_;
  claim_out_folder();
  IterationLog last;
  while (agent_steps_ < config_.total_agent_steps) {
    last = iterate();
    const bool lead = comm_->rank() == 0;
    if (lead) write_log(last);
    if (!std::isfinite(last.policy_loss) || !std::isfinite(last.value_loss) ||
        !std::isfinite(last.cause_loss) || !std::isfinite(last.cost_value_loss) ||
        !std::isfinite(lagrange_) || !std::isfinite(last.calibration_kl)) {
      throw std::runtime_error("non-finite loss at iteration " + std::to_string(iteration_) +
                               " (agent step " + std::to_string(agent_steps_) + "): policy " +
                               std::to_string(last.policy_loss) + ", value " +
                               std::to_string(last.value_loss) + ", cause " +
                               std::to_string(last.cause_loss) + ", cost value " +
                               std::to_string(last.cost_value_loss) + ", lambda " +
                               std::to_string(lagrange_) + ", calibration KL " +
                               std::to_string(last.calibration_kl) +
                               "; the last good checkpoint is in " + config_.out + "/checkpoint");
    }
    for (const auto& p : net_->parameters()) {
      if (!torch::isfinite(p).all().item<bool>()) {
        throw std::runtime_error("non-finite network parameter at iteration " +
                                 std::to_string(iteration_) + "; the last good checkpoint is in " +
                                 config_.out + "/checkpoint");
      }
    }
    if (config_.checkpoint_every > 0 && iteration_ % config_.checkpoint_every == 0) {
      save_checkpoint(config_.out + "/checkpoint");
    }
    if (!quiet && lead && (iteration_ % config_.log_every == 0)) {
      const double elapsed = seconds_since(start);
      const double rate = elapsed > 0 ? (agent_steps_ - start_steps) / elapsed : 0.0;
      std::cerr << progress_line(last, rate);
    }
  }
  save_checkpoint(config_.out + "/checkpoint");
  return last;
}

std::uint64_t Trainer::parameter_hash() const {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](const torch::Tensor& t) {
    const auto c = t.detach().contiguous().to(torch::kFloat32);
    const auto* bytes = static_cast<const unsigned char*>(c.data_ptr());
    for (std::int64_t i = 0; i < c.numel() * 4; ++i) {
      h ^= bytes[i];
      h *= 1099511628211ull;
    }
  };
  for (const auto& p : net_->parameters()) mix(p);
  for (const auto& b : net_->buffers()) mix(b);
  return h;
}

}  // namespace fmea::policy
