// Checkpoints of the trainer (trainer.hpp): everything a run needs to continue exactly, written
// to a temporary folder that replaces the old one last, and read back by Trainer::resume.
#include "checkpoint_state.hpp"
#include "fmea/policy/rollout.hpp"
#include "fmea/policy/trainer.hpp"
#include "run_folder.hpp"

#include "fmea/semantics/folder_lock.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <fcntl.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

namespace fmea::policy {
namespace {

namespace fs = std::filesystem;
using internal::CheckpointFile;
using internal::CheckpointState;

// The worlds of rank R in a checkpoint (rank 0's keep the one-process name).
std::string env_state_file(int rank) {
  return rank == 0 ? "env.bin" : "env.rank" + std::to_string(rank) + ".bin";
}

// The GRU actor's state of rank R's streams in a checkpoint.
std::string actor_state_file(int rank) {
  return rank == 0 ? "actor_state.bin" : "actor_state.rank" + std::to_string(rank) + ".bin";
}

// Set to 1 to load a checkpoint of format 1 (written before checksums), unverified.
constexpr char kAcceptUnverified[] = "FMEA_ACCEPT_UNVERIFIED_CHECKPOINT";

// Reads of a checkpoint that a run switched mid-way before one is taken as damaged.
constexpr int kReadAttempts = 3;

// Replaces the folder `target` by `fresh` in one step: both names always hold a whole checkpoint.
void switch_into_place(const fs::path& fresh, const fs::path& target) {
  std::error_code ec;
  const auto status = fs::symlink_status(target, ec);
  if (!fs::exists(status)) {
    if (::rename(fresh.c_str(), target.c_str()) != 0) {
      const int err = errno;
      throw std::runtime_error(target.string() + ": cannot move the new checkpoint into place: " +
                               std::strerror(err) + " (it is complete in " + fresh.string() + ")");
    }
    return;
  }
  if (!fs::is_directory(status)) {
    throw std::runtime_error(target.string() +
                             ": exists and is not a folder; refusing to replace it with a "
                             "checkpoint (the new one is complete in " + fresh.string() + ")");
  }
  if (::renameat2(AT_FDCWD, fresh.c_str(), AT_FDCWD, target.c_str(), RENAME_EXCHANGE) != 0) {
    const int err = errno;
    throw std::runtime_error(target.string() + ": cannot switch the new checkpoint into place: " +
                             std::strerror(err) + " (the previous one is kept; the new one is in " +
                             fresh.string() + ")");
  }
  fs::remove_all(fresh, ec);  // now the previous checkpoint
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
  std::error_code ec;
  fs::remove_all(tmp, ec);
  fs::remove_all(target.string() + ".old", ec);  // left by versions that switched in two steps
  try {
    fs::create_directories(tmp);
    // Serialized in memory and written by write_file_atomic, so that a failed write says why.
    {
      std::ostringstream model;
      torch::save(net_, model);
      semantics::write_file_atomic((tmp / "model.pt").string(), std::move(model).str());
    }
    optimizer_->save((tmp / "optimizer.pt").string());
    std::vector<std::string> names = {"model.pt", "optimizer.pt", "config.json", "semantics.json",
                                      "calibration_buffer.jsonl"};
    semantics::write_file_atomic((tmp / "config.json").string(),
                                 config_to_json(config_).dump(2) + "\n");
    semantics::save_graph(semantics::graph_from_tables(semantics_.current()),
                          (tmp / "semantics.json").string());
    semantics_.save_buffer((tmp / "calibration_buffer.jsonl").string());
    for (std::size_t r = 0; r < env_states.size(); ++r) {
      names.push_back(env_state_file(static_cast<int>(r)));
      semantics::write_file_atomic((tmp / names.back()).string(), env_states[r]);
    }
    for (std::size_t r = 0; r < actor_states.size(); ++r) {
      names.push_back(actor_state_file(static_cast<int>(r)));
      semantics::write_file_atomic((tmp / names.back()).string(), actor_states[r]);
    }
    CheckpointState state;
    state.iteration = iteration_;
    state.agent_steps = agent_steps_;
    state.rng = rng_;
    state.value_norm = {value_norm_.count(), value_norm_.mean(), value_norm_.m2()};
    state.cost_norm = {cost_norm_.count(), cost_norm_.mean(), cost_norm_.m2()};
    state.lagrange = lagrange_;
    state.world_size = comm_->size();
    // The checksums are of the bytes as they landed on disk.
    for (const auto& name : names) {
      state.files.push_back(internal::describe_checkpoint_file(
          name, semantics::read_input_file((tmp / name).string())));
    }
    semantics::write_file_atomic((tmp / "state.json").string(),
                                 internal::checkpoint_state_to_text(state));
  } catch (const std::exception& e) {
    fs::remove_all(tmp, ec);
    const bool kept = fs::is_directory(target, ec);
    throw std::runtime_error(dir + ": checkpoint not saved (" +
                             (kept ? "the previous one is kept" : "there was none") +
                             "): " + e.what());
  }
  switch_into_place(tmp, target);
}

std::unique_ptr<Trainer> Trainer::resume(const std::string& dir, std::shared_ptr<Communicator> comm,
                                         bool to_train) {
  if (!fs::is_directory(dir)) {
    throw std::runtime_error(dir + ": not a checkpoint (" +
                             (fs::exists(dir) ? "not a folder" : "no such folder") + ")");
  }
  if (!fs::exists(fs::path(dir) / "state.json")) {
    throw std::runtime_error(dir + ": not a checkpoint (missing state.json)");
  }
  if (!comm) comm = local_communicator();
  // To train on, the run's folder is locked before anything is read: a run still training there
  // keeps switching new checkpoints in, and is the one to refuse this run (FolderInUseError).
  std::unique_ptr<semantics::FolderLock> lock;
  if (to_train) {
    std::exception_ptr failure;
    if (comm->rank() == 0) {
      std::optional<TrainConfig> run;
      try {
        run = load_config_file(dir + "/config.json");
      } catch (const std::exception&) {
        // Unreadable: the checks below name the file; train() locks the folder if they pass.
      }
      try {
        if (run) {
          lock = std::make_unique<semantics::FolderLock>(run->out, internal::lock_holder(*run));
        }
      } catch (const std::exception&) {
        failure = std::current_exception();
      }
    }
    internal::throw_on_every_rank(*comm, failure, "take the run's folder");
  }
  // state.json, then every file it lists, is read and checked whole before anything is loaded:
  // a damaged checkpoint is refused naming the file, never half-applied. A run that switches a
  // new checkpoint in while this one is read (training on while `eval` reads it) changes
  // state.json: such a read is tried again rather than called damaged.
  const std::string state_path = dir + "/state.json";
  CheckpointState saved;
  std::map<std::string, std::string> content;  // file name -> verified bytes
  for (int attempt = 1;; ++attempt) {
    // Every file is stat'ed before it is opened: a FIFO would block the open, a device never end.
    semantics::require_regular_file(state_path);
    const std::string state_text = semantics::read_input_file(state_path, 1 << 20);
    try {
      saved = internal::parse_checkpoint_state(state_text, state_path);
      content.clear();
      for (const auto& f : saved.files) content[f.name] = internal::read_verified_file(dir, f);
      break;
    } catch (const std::exception& e) {
      std::string now;
      try {
        now = semantics::read_input_file(state_path, 1 << 20);
      } catch (const std::exception&) {
        // Gone or replaced mid-switch: changed, too.
      }
      if (now == state_text) throw;
      if (attempt == kReadAttempts) {
        throw std::runtime_error(std::string(e.what()) + " (" + dir + " changed " +
                                 std::to_string(kReadAttempts) +
                                 " times while it was read: a run is still writing it)");
      }
    }
  }
  const auto file = [&](const std::string& name) -> const std::string& {
    const auto it = content.find(name);
    if (it != content.end()) return it->second;
    if (saved.format != 1) {
      throw std::runtime_error(dir + ": not a whole checkpoint (state.json lists no " + name +
                               ")");
    }
    const std::string path = dir + "/" + name;
    if (!fs::exists(path)) throw std::runtime_error(dir + ": not a checkpoint (missing " + name + ")");
    semantics::require_regular_file(path);
    return content[name] = semantics::read_input_file(path);
  };
  if (saved.format == 1) {
    const char* accept = std::getenv(kAcceptUnverified);
    if (!accept || std::string(accept) != "1") {
      throw std::runtime_error(
          dir + ": checkpoint written before checkpoints carried checksums (state.json has no "
                "\"format\"); its files cannot be verified, so it is refused. To load it "
                "anyway, unverified, set " + std::string(kAcceptUnverified) + "=1");
    }
    std::cerr << "warning: " << dir << ": checkpoint without checksums loaded unverified ("
              << kAcceptUnverified << "=1)\n";
  }
  for (const auto& f : saved.files) content[f.name] = internal::read_verified_file(dir, f);

  const std::string config_path = dir + "/config.json";
  const auto raw = semantics::parse_json_strict(file("config.json"), config_path);
  TrainConfig config = config_from_json(raw, config_path);
  // A checkpoint written before the learner's switches existed trained the earlier learner: its
  // network has the earlier shapes and its rewards the raw cell count.
  if (!raw.contains("view_centre")) config.view_centre = false;
  if (!raw.contains("centralized_critic")) config.centralized_critic = false;
  if (!raw.contains("normalize_reward")) config.normalize_reward = false;
  // ... and one written before the state encoder's width was a setting had 32 channels.
  if (!raw.contains("state_encoder_channels")) config.state_encoder_channels = 32;
  // ... and one written before the frontier features existed saw only its view.
  if (!raw.contains("frontier_features")) config.frontier_features = false;
  // ... and one written before the state encoder had a choice of form had the strided one.
  if (!raw.contains("state_encoder")) config.state_encoder = "strided";
  // ... and one written before the shaping had a reference charged beta * rho.
  if (!raw.contains("shaping_reference")) config.shaping_reference = "none";
  auto trainer = std::make_unique<Trainer>(config, std::move(comm));
  const int world_size = saved.world_size;
  if (world_size != trainer->comm_->size()) {
    throw std::runtime_error(dir + ": checkpoint of a run with " + std::to_string(world_size) +
                             " processes; resume it with as many (this run has " +
                             std::to_string(trainer->comm_->size()) + ")");
  }
  const int rank = trainer->comm_->rank();
  // Fetched (and so required) before anything is loaded.
  for (const std::string name : {"model.pt", "optimizer.pt", "semantics.json",
                                 "calibration_buffer.jsonl"}) {
    (void)file(name);
  }
  const std::string& env_bytes = file(env_state_file(rank));
  if (config.actor_gru && saved.format == 1 && !fs::exists(dir + "/" + actor_state_file(rank))) {
    throw std::runtime_error(dir + ": not a checkpoint of a GRU actor run (missing " +
                             actor_state_file(rank) + ")");
  }
  const std::string* actor_bytes = config.actor_gru ? &file(actor_state_file(rank)) : nullptr;

  // Errors of the loaders that do not name what they read.
  const auto load_named = [&](const std::string& name, const auto& load) {
    try {
      load();
    } catch (const c10::Error& e) {
      throw std::runtime_error(dir + "/" + name + ": cannot be loaded: " +
                               e.what_without_backtrace());
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(dir + "/" + name + ": " + e.what());
    }
  };
  load_named("model.pt", [&] {
    std::istringstream in(file("model.pt"));
    torch::load(trainer->net_, in);
  });
  load_named("optimizer.pt",
             [&] { trainer->optimizer_->load_bytes(file("optimizer.pt"), dir + "/optimizer.pt"); });
  trainer->semantics_.set_current(semantics::tables_from_graph(
      semantics::parse_graph(file("semantics.json"), dir + "/semantics.json")));
  trainer->semantics_.load_buffer(file("calibration_buffer.jsonl"),
                                  dir + "/calibration_buffer.jsonl");
  load_named(env_state_file(rank), [&] { trainer->envs_->load_state(env_bytes); });
  if (actor_bytes) trainer->load_actor_state(*actor_bytes, dir + "/" + actor_state_file(rank));
  trainer->iteration_ = saved.iteration;
  trainer->agent_steps_ = saved.agent_steps;
  trainer->rng_ = saved.rng;
  trainer->value_norm_.set_state(saved.value_norm[0], saved.value_norm[1], saved.value_norm[2]);
  trainer->cost_norm_.set_state(saved.cost_norm[0], saved.cost_norm[1], saved.cost_norm[2]);
  trainer->lagrange_ = saved.lagrange;
  trainer->net_->fmea->set_tables(trainer->semantics_.current(), config.severity_weights);
  trainer->comm_->broadcast(trainer->net_->parameters());
  trainer->out_lock_ = std::move(lock);
  return trainer;
}

}  // namespace fmea::policy
