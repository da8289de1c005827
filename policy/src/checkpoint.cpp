// Checkpoints of the trainer (trainer.hpp): everything a run needs to continue exactly, written
// to a temporary folder that replaces the old one last, and read back by Trainer::resume.
#include "fmea/policy/rollout.hpp"
#include "fmea/policy/trainer.hpp"

#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <random>
#include <filesystem>
#include <sstream>

namespace fmea::policy {
namespace {

void write_json_atomic(const std::string& path, const nlohmann::json& j) {
  semantics::write_file_atomic(path, j.dump(2) + "\n");
}

std::string rng_state(const std::mt19937_64& rng) {
  std::ostringstream o;
  o << rng;
  return o.str();
}

// The worlds of rank R in a checkpoint (rank 0's keep the one-process name).
std::string env_state_file(int rank) {
  return rank == 0 ? "env.bin" : "env.rank" + std::to_string(rank) + ".bin";
}

// The GRU actor's state of rank R's streams in a checkpoint.
std::string actor_state_file(int rank) {
  return rank == 0 ? "actor_state.bin" : "actor_state.rank" + std::to_string(rank) + ".bin";
}

// The contents of state.json, checked.
struct CheckpointState {
  int iteration = 0;
  std::int64_t agent_steps = 0;
  std::mt19937_64 rng;
  std::array<double, 3> value_norm{}, cost_norm{};  // count, mean, M2
  double lagrange = 0.0;
  int world_size = 1;
};

// Reads state.json strictly (duplicate keys, depth, size: semantics/strict_json.hpp) and checks
// every field; std::runtime_error names the file, the field and what was expected.
CheckpointState read_checkpoint_state(const std::string& path) {
  const auto state = semantics::parse_json_strict(semantics::read_input_file(path, 1 << 20), path);
  auto fail = [&](const std::string& key, const std::string& expected) -> void {
    throw std::runtime_error(path + ": '" + key + "' must be " + expected +
                             (state.contains(key) ? ", got " + semantics::describe_json(state[key])
                                                  : " (missing)"));
  };
  if (!state.is_object()) throw std::runtime_error(path + ": expected a JSON object");
  CheckpointState out;
  const auto int_field = [&](const char* key, std::int64_t max) {
    const auto v = state.contains(key) ? semantics::json_int_in(state[key], 0, max) : std::nullopt;
    if (!v) fail(key, "an integer in [0, " + std::to_string(max) + "]");
    return *v;
  };
  out.iteration = static_cast<int>(int_field("iteration", std::numeric_limits<int>::max()));
  out.agent_steps = int_field("agent_steps", std::numeric_limits<std::int64_t>::max());
  if (!state.contains("rng") || !state["rng"].is_string()) fail("rng", "the generator's state");
  {
    std::istringstream in(state["rng"].get<std::string>());
    in >> out.rng;
    // The standard stream form of mt19937_64 is 312 numbers and a position; anything else fails
    // or leaves text behind. (std::ws on a stream already at its end would set failbit.)
    bool ok = !in.fail();
    if (ok && !in.eof()) {
      in >> std::ws;
      ok = in.eof();
    }
    if (!ok) fail("rng", "the generator's state (312 words and a position)");
  }
  const auto normalizer = [&](const char* key, std::array<double, 3>* to) {
    const auto& v = state.contains(key) ? state[key] : nlohmann::json();
    bool ok = v.is_array() && v.size() == 3;
    for (std::size_t i = 0; ok && i < 3; ++i) {
      ok = v[i].is_number() && std::isfinite(v[i].get<double>());
      if (ok) (*to)[i] = v[i].get<double>();
    }
    ok = ok && (*to)[0] >= 0 && (*to)[2] >= 0;
    if (!ok) fail(key, "[count >= 0, mean, M2 >= 0] (3 finite numbers)");
  };
  normalizer("value_norm", &out.value_norm);
  normalizer("cost_norm", &out.cost_norm);
  if (!state.contains("lagrange") || !state["lagrange"].is_number() ||
      !std::isfinite(state["lagrange"].get<double>()) || state["lagrange"].get<double>() < 0) {
    fail("lagrange", "a finite number >= 0");
  }
  out.lagrange = state["lagrange"].get<double>();
  if (state.contains("world_size")) {
    out.world_size = static_cast<int>(int_field("world_size", 1 << 20));
    if (out.world_size < 1) fail("world_size", "an integer >= 1");
  }
  return out;
}

constexpr char kActorStateMagic[8] = {'F', 'M', 'E', 'A', 'G', 'R', 'U', '1'};

}  // namespace

// "FMEAGRU1", int64 streams K, int64 width H, K * H float32 states, K float32 episode starts.
std::string Trainer::actor_state_bytes() const {
  const std::int64_t k = actor_state_.size(0), h = actor_state_.size(1);
  const auto state = actor_state_.contiguous();
  std::string bytes(kActorStateMagic, sizeof kActorStateMagic);
  bytes.append(reinterpret_cast<const char*>(&k), sizeof k);
  bytes.append(reinterpret_cast<const char*>(&h), sizeof h);
  bytes.append(reinterpret_cast<const char*>(state.data_ptr<float>()),
               sizeof(float) * static_cast<std::size_t>(k * h));
  bytes.append(reinterpret_cast<const char*>(episode_start_.data()),
               sizeof(float) * episode_start_.size());
  return bytes;
}

void Trainer::load_actor_state(const std::string& bytes, const std::string& where) {
  const std::int64_t k = actor_state_.size(0), h = actor_state_.size(1);
  const std::size_t expected = sizeof kActorStateMagic + 2 * sizeof(std::int64_t) +
                               sizeof(float) * static_cast<std::size_t>(k * h + k);
  std::int64_t file_k = -1, file_h = -1;
  if (bytes.size() >= sizeof kActorStateMagic + 2 * sizeof(std::int64_t)) {
    std::memcpy(&file_k, bytes.data() + sizeof kActorStateMagic, sizeof file_k);
    std::memcpy(&file_h, bytes.data() + sizeof kActorStateMagic + sizeof file_k, sizeof file_h);
  }
  if (bytes.compare(0, sizeof kActorStateMagic, kActorStateMagic, sizeof kActorStateMagic) != 0) {
    throw std::runtime_error(where + ": not a GRU actor state (bad magic)");
  }
  if (file_k != k || file_h != h || bytes.size() != expected) {
    throw std::runtime_error(where + ": GRU actor state of " + std::to_string(file_k) +
                             " streams x " + std::to_string(file_h) + " units, " +
                             std::to_string(bytes.size()) + " bytes; this run has " +
                             std::to_string(k) + " x " + std::to_string(h) + " (" +
                             std::to_string(expected) + " bytes)");
  }
  const char* p = bytes.data() + sizeof kActorStateMagic + 2 * sizeof(std::int64_t);
  actor_state_ = torch::empty({k, h});
  std::memcpy(actor_state_.data_ptr<float>(), p, sizeof(float) * static_cast<std::size_t>(k * h));
  std::memcpy(episode_start_.data(), p + sizeof(float) * static_cast<std::size_t>(k * h),
              sizeof(float) * static_cast<std::size_t>(k));
}

void Trainer::save_checkpoint(const std::string& dir) const {
  namespace fs = std::filesystem;
  // Everything but the worlds is identical on every rank; the worlds come to rank 0.
  const std::vector<std::string> env_states = comm_->size() == 1
                                                  ? std::vector<std::string>{envs_->save_state()}
                                                  : comm_->allgather(envs_->save_state());
  std::vector<std::string> actor_states;
  if (config_.actor_gru) {
    actor_states = comm_->size() == 1 ? std::vector<std::string>{actor_state_bytes()}
                                      : comm_->allgather(actor_state_bytes());
  }
  if (comm_->rank() != 0) return;
  const fs::path target(dir);
  const fs::path tmp = target.string() + ".tmp";
  const fs::path old = target.string() + ".old";
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp);
  torch::save(net_, (tmp / "model.pt").string());
  optimizer_->save((tmp / "optimizer.pt").string());
  write_json_atomic((tmp / "config.json").string(), config_to_json(config_));
  semantics::save_graph(semantics::graph_from_tables(semantics_.current()),
                        (tmp / "semantics.json").string());
  semantics_.save_buffer((tmp / "calibration_buffer.jsonl").string());
  for (std::size_t r = 0; r < env_states.size(); ++r) {
    semantics::write_file_atomic((tmp / env_state_file(static_cast<int>(r))).string(),
                                 env_states[r]);
  }
  for (std::size_t r = 0; r < actor_states.size(); ++r) {
    semantics::write_file_atomic((tmp / actor_state_file(static_cast<int>(r))).string(),
                                 actor_states[r]);
  }
  nlohmann::json state = {
      {"iteration", iteration_},
      {"agent_steps", agent_steps_},
      {"rng", rng_state(rng_)},
      {"value_norm", {value_norm_.count(), value_norm_.mean(), value_norm_.m2()}},
      {"cost_norm", {cost_norm_.count(), cost_norm_.mean(), cost_norm_.m2()}},
      {"lagrange", lagrange_},
      {"world_size", comm_->size()},
  };
  write_json_atomic((tmp / "state.json").string(), state);
  // Switch folders last, so a crash leaves either the old or the new checkpoint whole.
  fs::remove_all(old, ec);
  if (fs::exists(target)) fs::rename(target, old);
  fs::rename(tmp, target);
  fs::remove_all(old, ec);
}

std::unique_ptr<Trainer> Trainer::resume(const std::string& dir,
                                         std::shared_ptr<Communicator> comm) {
  namespace fs = std::filesystem;
  for (const char* f : {"model.pt", "optimizer.pt", "config.json", "state.json", "semantics.json",
                        "env.bin", "calibration_buffer.jsonl"}) {
    if (!fs::exists(fs::path(dir) / f)) {
      throw std::runtime_error(dir + ": not a checkpoint (missing " + f + ")");
    }
  }
  TrainConfig config = load_config_file(dir + "/config.json");
  {
    // A checkpoint written before the learner's switches existed trained the earlier learner:
    // its network has the earlier shapes and its rewards the raw cell count.
    const auto raw = nlohmann::json::parse(semantics::read_file(dir + "/config.json"));
    if (!raw.contains("view_centre")) config.view_centre = false;
    if (!raw.contains("centralized_critic")) config.centralized_critic = false;
    if (!raw.contains("normalize_reward")) config.normalize_reward = false;
  }
  // state.json is read and checked whole before anything is loaded: a damaged file is refused,
  // never half-applied.
  const CheckpointState saved = read_checkpoint_state(dir + "/state.json");
  auto trainer = std::make_unique<Trainer>(config, std::move(comm));
  const int world_size = saved.world_size;
  if (world_size != trainer->comm_->size()) {
    throw std::runtime_error(dir + ": checkpoint of a run with " + std::to_string(world_size) +
                             " processes; resume it with as many (this run has " +
                             std::to_string(trainer->comm_->size()) + ")");
  }
  torch::load(trainer->net_, dir + "/model.pt");
  trainer->optimizer_->load(dir + "/optimizer.pt");
  trainer->semantics_.set_current(
      semantics::tables_from_graph(semantics::load_graph(dir + "/semantics.json")));
  trainer->semantics_.load_buffer(dir + "/calibration_buffer.jsonl");
  trainer->envs_->load_state(
      semantics::read_file(dir + "/" + env_state_file(trainer->comm_->rank())));
  if (config.actor_gru) {
    const auto file = dir + "/" + actor_state_file(trainer->comm_->rank());
    if (!fs::exists(file)) {
      throw std::runtime_error(dir + ": not a checkpoint of a GRU actor run (missing " +
                               actor_state_file(trainer->comm_->rank()) + ")");
    }
    trainer->load_actor_state(semantics::read_file(file), file);
  }
  trainer->iteration_ = saved.iteration;
  trainer->agent_steps_ = saved.agent_steps;
  trainer->rng_ = saved.rng;
  trainer->value_norm_.set_state(saved.value_norm[0], saved.value_norm[1], saved.value_norm[2]);
  trainer->cost_norm_.set_state(saved.cost_norm[0], saved.cost_norm[1], saved.cost_norm[2]);
  trainer->lagrange_ = saved.lagrange;
  trainer->net_->fmea->set_tables(trainer->semantics_.current(), config.severity_weights);
  trainer->comm_->broadcast(trainer->net_->parameters());
  if (trainer->comm_->rank() == 0) trainer->trim_logs();
  return trainer;
}


}  // namespace fmea::policy
