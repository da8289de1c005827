// ProcessGroupGloo.hpp declares its classes only under USE_C10D_GLOO, which Torch's CMake
// package defines for its users.
#include "fmea/policy/distributed.hpp"

#include <torch/torch.h>
#include <torch/csrc/distributed/c10d/FileStore.hpp>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace fmea::policy {
namespace {

using Clock = std::chrono::steady_clock;

class LocalCommunicator final : public Communicator {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void broadcast(const std::vector<torch::Tensor>&) override {}
  void allreduce_mean(const std::vector<torch::Tensor>&) override {}
  void allreduce_sum(std::vector<double>*) override {}
  std::vector<std::string> allgather(const std::string& bytes) override { return {bytes}; }
  void barrier() override {}
  double seconds_in_collectives() const override { return 0.0; }
};

std::string seconds_text(double s) {
  std::ostringstream o;
  o << s;
  return o.str();
}

bool is_loopback(const std::string& addr) {
  return addr == "localhost" || addr.rfind("127.", 0) == 0 || addr == "::1";
}

// All tensors as one contiguous float32 buffer, and back.
torch::Tensor flatten(const std::vector<torch::Tensor>& tensors) {
  std::vector<torch::Tensor> flat;
  flat.reserve(tensors.size());
  for (const auto& t : tensors) flat.push_back(t.detach().reshape({-1}));
  return torch::cat(flat);
}

void unflatten(const torch::Tensor& flat, const std::vector<torch::Tensor>& tensors) {
  torch::NoGradGuard no_grad;
  std::int64_t offset = 0;
  for (const auto& t : tensors) {
    const auto n = t.numel();
    t.detach().view({-1}).copy_(flat.narrow(0, offset, n));
    offset += n;
  }
}

class GlooCommunicator final : public Communicator {
 public:
  explicit GlooCommunicator(const DistributedOptions& o) : options_(o) {
    const auto timeout =
        std::chrono::milliseconds(static_cast<std::int64_t>(o.timeout_seconds * 1000.0));
    c10::intrusive_ptr<c10d::Store> store;
    try {
      if (!o.file_store.empty()) {
        store = c10::make_intrusive<c10d::FileStore>(o.file_store, o.world_size);
        store->setTimeout(timeout);
      } else {
        c10d::TCPStoreOptions so;
        so.port = static_cast<std::uint16_t>(o.master_port);
        so.isServer = o.rank == 0;
        so.numWorkers = static_cast<std::size_t>(o.world_size);
        so.waitWorkers = true;
        so.timeout = timeout;
        store = c10::make_intrusive<c10d::TCPStore>(o.master_addr, so);
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(o.describe() + ": rendezvous failed within " +
                               seconds_text(o.timeout_seconds) + " s (" +
                               (o.rank == 0 ? "not every rank joined the store"
                                            : "could not reach the store; is rank 0 running "
                                              "and MASTER_ADDR/MASTER_PORT right?") +
                               "): " + first_line(e.what()));
    }
    auto pg_options = c10d::ProcessGroupGloo::Options::create(timeout);
    // A loopback master means one host: bind the peers' connections to loopback too. Otherwise
    // GLOO_SOCKET_IFNAME names the interface (as in PyTorch), else the hostname's address.
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname) {
      pg_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    } else if (is_loopback(o.master_addr) || !o.file_store.empty()) {
      pg_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    } else {
      pg_options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    }
    pg_options->threads = 1;
    try {
      group_ = c10::make_intrusive<c10d::ProcessGroupGloo>(store, o.rank, o.world_size, pg_options);
    } catch (const std::exception& e) {
      throw std::runtime_error(o.describe() + ": could not connect to every peer within " +
                               seconds_text(o.timeout_seconds) + " s: " + first_line(e.what()));
    }
    store_ = store;
  }

  int rank() const override { return options_.rank; }
  int size() const override { return options_.world_size; }

  void broadcast(const std::vector<torch::Tensor>& tensors) override {
    if (tensors.empty()) return;
    auto flat = flatten(tensors);
    std::vector<torch::Tensor> io{flat};
    run("broadcast", [&] { return group_->broadcast(io); });
    unflatten(flat, tensors);
  }

  void allreduce_mean(const std::vector<torch::Tensor>& tensors) override {
    if (tensors.empty()) return;
    auto flat = flatten(tensors);
    std::vector<torch::Tensor> io{flat};
    run("allreduce", [&] { return group_->allreduce(io); });
    flat.div_(static_cast<double>(size()));
    unflatten(flat, tensors);
  }

  void allreduce_sum(std::vector<double>* values) override {
    if (values->empty()) return;
    auto t = torch::from_blob(values->data(), {static_cast<std::int64_t>(values->size())},
                              torch::kFloat64);
    std::vector<torch::Tensor> io{t};
    run("allreduce", [&] { return group_->allreduce(io); });
  }

  std::vector<std::string> allgather(const std::string& bytes) override {
    const int n = size();
    // Lengths first, then every rank's bytes padded to the longest.
    std::vector<torch::Tensor> in{
        torch::full({1}, static_cast<std::int64_t>(bytes.size()), torch::kInt64)};
    std::vector<std::vector<torch::Tensor>> out(1);
    for (int r = 0; r < n; ++r) out[0].push_back(torch::empty({1}, torch::kInt64));
    run("allgather", [&] { return group_->allgather(out, in); });
    std::vector<std::int64_t> lengths(n);
    std::int64_t longest = 1;
    for (int r = 0; r < n; ++r) {
      lengths[r] = out[0][r].item<std::int64_t>();
      longest = std::max(longest, lengths[r]);
    }
    auto padded = torch::zeros({longest}, torch::kUInt8);
    std::memcpy(padded.data_ptr(), bytes.data(), bytes.size());
    std::vector<torch::Tensor> data_in{padded};
    std::vector<std::vector<torch::Tensor>> data_out(1);
    for (int r = 0; r < n; ++r) data_out[0].push_back(torch::empty({longest}, torch::kUInt8));
    run("allgather", [&] { return group_->allgather(data_out, data_in); });
    std::vector<std::string> result(n);
    for (int r = 0; r < n; ++r) {
      result[r].assign(static_cast<const char*>(data_out[0][r].data_ptr()),
                       static_cast<std::size_t>(lengths[r]));
    }
    return result;
  }

  void barrier() override {
    run("barrier", [&] { return group_->barrier(); });
  }

  double seconds_in_collectives() const override { return seconds_; }

 private:
  static std::string first_line(const std::string& what) { return what.substr(0, what.find('\n')); }

  template <typename Start>
  void run(const char* what, Start start) {
    const auto t0 = Clock::now();
    try {
      start()->wait();
    } catch (const std::exception& e) {
      throw std::runtime_error(
          options_.describe() + ": " + what + " failed (a peer died, or did not answer within " +
          seconds_text(options_.timeout_seconds) + " s): " + first_line(e.what()));
    }
    seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
  }

  DistributedOptions options_;
  c10::intrusive_ptr<c10d::Store> store_;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group_;
  double seconds_ = 0.0;
};

int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  if (!v || !*v) return fallback;
  std::istringstream in(v);
  long long parsed = 0;
  in >> parsed;
  if (in.fail() || !in.eof() || parsed < std::numeric_limits<int>::min() ||
      parsed > std::numeric_limits<int>::max()) {
    throw std::invalid_argument(std::string("environment variable ") + name + "='" + v +
                                "': expected an integer");
  }
  return static_cast<int>(parsed);
}

}  // namespace

bool DistributedOptions::is_valid(std::string* error) const {
  auto fail = [&](const std::string& what) {
    *error = what;
    return false;
  };
  if (world_size < 1) return fail("world_size must be >= 1, got " + std::to_string(world_size));
  if (rank < 0 || rank >= world_size) {
    return fail("rank must be in [0, world_size) = [0, " + std::to_string(world_size) + "), got " +
                std::to_string(rank));
  }
  if (local_rank < 0) return fail("local_rank must be >= 0, got " + std::to_string(local_rank));
  if (master_port < 1 || master_port > 65535) {
    return fail("master_port must be in [1, 65535], got " + std::to_string(master_port));
  }
  if (master_addr.empty() && file_store.empty()) return fail("master_addr is empty");
  if (!(timeout_seconds > 0.0)) return fail("timeout_seconds must be > 0");
  return true;
}

std::string DistributedOptions::describe() const {
  return "rank " + std::to_string(rank) + " of " + std::to_string(world_size) +
         (file_store.empty() ? " (store " + master_addr + ":" + std::to_string(master_port) + ")"
                             : " (file store " + file_store + ")");
}

DistributedOptions distributed_options_from_environment() {
  DistributedOptions o;
  o.rank = env_int("RANK", o.rank);
  o.world_size = env_int("WORLD_SIZE", o.world_size);
  o.local_rank = env_int("LOCAL_RANK", o.local_rank);
  o.master_port = env_int("MASTER_PORT", o.master_port);
  if (const char* addr = std::getenv("MASTER_ADDR"); addr && *addr) o.master_addr = addr;
  return o;
}

std::shared_ptr<Communicator> local_communicator() { return std::make_shared<LocalCommunicator>(); }

std::shared_ptr<Communicator> connect(const DistributedOptions& options) {
  std::string error;
  if (!options.is_valid(&error)) {
    throw std::invalid_argument("invalid distributed options: " + error);
  }
  if (options.world_size == 1) return local_communicator();
  return std::make_shared<GlooCommunicator>(options);
}

}  // namespace fmea::policy
