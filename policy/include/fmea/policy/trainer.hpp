// Trainer: MAPPO (CTDE, parameter sharing) on the hazardous coverage world, with the FMEA safety
// context. One iteration reads top to bottom:
//   collect    B worlds x T steps with the current policy (inference mode, one batched forward
//              for all agents of all worlds per step); diagnostic events go to the semantics
//   advantages GAE on the shaped reward, value normalization
//   update     epochs x minibatches of the clipped surrogate + clipped value loss + cause-belief
//              cross-entropy - entropy bonus; gradient-norm clip
//   calibrate  fmea-net only: one bounded online calibration of the tables from the event
//              buffer; the new tables are copied into the FMEA layer (the policy loss never
//              changes them)
//   log        one CSV and one JSONL row per iteration; a progress line with rate and ETA
// Methods (task-only, scalar-penalty, static-fmea, fmea-net, ablations, the constrained
// baselines) differ only in TrainConfig switches, which apply_method sets; the trainer reads the
// switches, never the method's name. One concept per file: rollout.cpp (collect), ppo_update.cpp
// (advantages and update), macpo_step.cpp (MACPO's actor step), run_log.cpp (the run's folder:
// its lock, logs and progress), checkpoint.cpp (save and resume), trainer.cpp (construction and
// the loop).
//
// Data parallel (a Communicator of size W > 1, distributed.hpp): every rank steps its own
// num_envs worlds, the shard of rank r of a VecEnv of W * num_envs worlds (vec_env.hpp); the
// action generator runs in lockstep on all ranks (each rank draws every rank's uniforms and uses
// its own), so minibatch permutations agree; advantage and value-normalizer statistics, episode
// metrics and losses are reduced over the ranks; `minibatch` is the global minibatch (each rank
// takes minibatch / W of it) and its gradient, averaged over the ranks every minibatch, is the
// one-process gradient of the union; fmea-net calibrates on every rank's events, so the tables
// stay identical. Only rank 0 writes logs and checkpoints (and locks the folder). MACPO's
// trust-region step is one-process only. docs/training.md lists what equals a one-process run
// exactly.
#pragma once

#include "fmea/env/vec_env.hpp"
#include "fmea/policy/config.hpp"
#include "fmea/policy/distributed.hpp"
#include "fmea/policy/flat_adam.hpp"
#include "fmea/policy/networks.hpp"
#include "fmea/policy/ppo.hpp"
#include "fmea/policy/rollout.hpp"
#include "fmea/policy/semantics_state.hpp"
#include "fmea/policy/trust_region.hpp"

#include <torch/optim/adam.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace fmea::semantics {
class FolderLock;
}

namespace fmea::policy {
namespace internal {
struct RolloutEvents;
}

// Everything logged for one iteration (the CSV columns, in this order).
struct IterationLog {
  int iteration = 0;
  std::int64_t env_steps = 0;    // world steps so far (B per collect step)
  std::int64_t agent_steps = 0;  // env_steps * N
  int episodes = 0;              // finished this iteration
  double episodic_return = 0.0;  // mean over finished episodes (task reward)
  double safe_coverage = 0.0;    // mean, in [0, 1]
  double violations = 0.0;       // mean per episode
  double true_risk = 0.0;        // mean J_risk per episode
  double module_risk = 0.0;      // mean per-step rho from the FMEA layer (live agents)
  double episode_cost = 0.0;     // mean per-episode sum of costs (= true_risk)
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0, cause_loss = 0.0;
  double cause_accuracy = 0.0;   // argmax of the cause head vs the privileged label
  double approx_kl = 0.0, clip_fraction = 0.0, cost_value_loss = 0.0;
  double explained_variance = 0.0;  // of the rollout's value predictions (all ranks' samples)
  double lagrange_multiplier = 0.0;
  double trust_region_accepted = 0.0;  // MACPO: fraction of agent steps the line search kept
  double episode_length = 0.0;         // mean over finished episodes
  double calibration_kl = 0.0;         // sum over rows of KL(current || prior)
  double calibration_max_change = 0.0; // largest |current - prior| of any entry
  double calibration_truth_max_error = 0.0; // largest |current - world truth| of any entry
  int calibration_events = 0;          // events in the buffer
  double time_env = 0.0, time_inference = 0.0, time_update = 0.0, time_calibration = 0.0;
  double time_comm = 0.0;              // in collectives (0 in one process); part of the others
  double agent_steps_per_second = 0.0; // all ranks' agent steps
};

// Column names of IterationLog, in the CSV order (losses/approx_kl, charts/episodic_return, ...).
const std::vector<std::string>& iteration_log_columns();
std::vector<double> iteration_log_values(const IterationLog& log);

class Trainer {
 public:
  // Validates the config (std::invalid_argument with the problem) and builds worlds, networks
  // and optimizer. Does not touch the file system. `comm` (default: one process) makes this
  // trainer rank comm->rank() of a data-parallel run; every rank passes the same config, and
  // rank 0's initial parameters are broadcast.
  explicit Trainer(TrainConfig config, std::shared_ptr<Communicator> comm = nullptr);
  ~Trainer();

  // Runs iterations until total_agent_steps, writing logs and checkpoints under config.out and a
  // progress line to stderr (unless quiet). Returns the last iteration's log.
  // Before anything is written it claims config.out (claim_out_folder).
  IterationLog train(bool quiet = false);
  // Claims config.out for this trainer's life, once (later calls do nothing): takes the folder's
  // lock (semantics::FolderLock on OUT/.lock; semantics::FolderInUseError naming the other run if
  // one holds it), writes OUT/config.json and drops log rows of iterations after the current one
  // (those a run killed after its last checkpoint wrote). train() calls it; a caller may call it
  // first to be refused before it prints or does anything else. Data parallel: every rank calls
  // it, rank 0 claims, and every rank throws if rank 0 could not.
  void claim_out_folder();
  // One iteration: collect, advantages, update, calibrate.
  IterationLog iterate();

  // Writes DIR/{model.pt, optimizer.pt, state.json, config.json, semantics.json, env.bin}
  // atomically (each file through a temporary, the folder switched last). Data parallel: every
  // rank calls it; rank 0 writes, with the other ranks' worlds in env.rank<R>.bin.
  void save_checkpoint(const std::string& dir) const;
  // A trainer that continues exactly where the checkpoint stopped; data parallel: with the world
  // size that saved it (every rank reads `dir`). Reads only (evaluating the checkpoint of a run
  // in progress leaves that run's folder alone; a read that overlaps the run's switch to a newer
  // checkpoint is retried), unless `to_train`: then it first takes the lock of the run's folder
  // (the checkpoint config's `out`, as claim_out_folder does), so that a second
  // `train --resume` of a run still training is refused (FolderInUseError) before it reads.
  static std::unique_ptr<Trainer> resume(const std::string& dir,
                                         std::shared_ptr<Communicator> comm = nullptr,
                                         bool to_train = false);

  const TrainConfig& config() const { return config_; }
  // Changes the run's total (e.g. to train a resumed run further; throws unless > 0). Only
  // train()'s loop and progress line read it, so a run extended from A to B agent-steps trains
  // like one configured for B from the start.
  void set_total_agent_steps(std::int64_t total);
  Communicator& communicator() const { return *comm_; }
  ActorCritic& network() { return net_; }
  const SemanticsState& semantics() const { return semantics_; }
  std::int64_t agent_steps() const { return agent_steps_; }
  int iteration() const { return iteration_; }
  // FNV-1a hash of every parameter and buffer of the network (for equality checks).
  std::uint64_t parameter_hash() const;
  // What the last iteration collected (rewards as the learner saw them, advantages, ...).
  const Rollout& last_rollout() const;

 private:
  void collect(IterationLog* log);
  void update(IterationLog* log);
  // MACPO: the per-agent sequential trust-region step on the actor heads.
  void update_macpo_actors(IterationLog* log, const torch::Tensor& reward_advantage,
                           const torch::Tensor& cost_advantage);
  void write_log(const IterationLog& log) const;
  // The progress line after an iteration (rate in agent-steps/s over this train() call).
  std::string progress_line(const IterationLog& last, double rate) const;
  // Critic output -> value, and return -> critic target, through the normalizer when on.
  float to_value(const ValueNormalizer& n, float x) const {
    return config_.value_normalization ? n.denormalize(x) : x;
  }
  float to_target(const ValueNormalizer& n, float x) const {
    return config_.value_normalization ? n.normalize(x) : x;
  }
  // Drops log rows of iterations after the current one (a resumed run's).
  void trim_logs() const;

  // Data parallel: the worlds' diagnostic events of this rollout, gathered before calibration.
  void observe_gathered_events();

  TrainConfig config_;
  std::shared_ptr<Communicator> comm_;
  env::EnvConfig env_config_;
  std::unique_ptr<env::VecEnv> envs_;
  NetworkShape shape_;
  ActorCritic net_{nullptr};
  std::unique_ptr<FlatAdam> optimizer_;
  SemanticsState semantics_;
  ValueNormalizer value_norm_;
  ValueNormalizer cost_norm_;
  std::mt19937_64 rng_;
  std::unique_ptr<Rollout> rollout_;
  // Data parallel: this rank's diagnostic events of the rollout, gathered before calibration.
  std::unique_ptr<internal::RolloutEvents> gathered_events_;
  std::int64_t agent_steps_ = 0;
  int iteration_ = 0;
  double lagrange_ = 0.0;
  // GRU actor: each stream's state after the last step, and 1 where the next step begins an
  // episode (carried across iterations; in the checkpoint).
  torch::Tensor actor_state_;
  std::vector<float> episode_start_;
  // Held from train()'s claim of config.out (or resume's, to train) to the end of the trainer
  // (rank 0 only).
  std::unique_ptr<semantics::FolderLock> out_lock_;
  bool out_claimed_ = false;
  std::string actor_state_bytes() const;
  void load_actor_state(const std::string& bytes, const std::string& where);
};

// Builds the world configuration a TrainConfig describes (training maps).
env::EnvConfig make_env_config(const TrainConfig& config);
// The network a TrainConfig trains, for a world of that layout and a prior of those nodes.
NetworkShape network_shape(const TrainConfig& config, const env::ObservationLayout& layout,
                           const semantics::Tables& prior);

}  // namespace fmea::policy
