// Distributed: the collectives a data-parallel trainer needs, on LibTorch's c10d with Gloo.
//
// Ranks meet the way PyTorch jobs do (torchrun, or by hand): RANK, WORLD_SIZE, MASTER_ADDR,
// MASTER_PORT (and LOCAL_RANK) in the environment, read by `distributed_options_from_environment`;
// rank 0 hosts the rendezvous store (a c10d TCPStore) at MASTER_ADDR:MASTER_PORT, every rank then
// joins one Gloo process group. A world of size 1 needs none of it: `connect` returns the local
// communicator, whose collectives return their input.
//
// Every collective is blocking and must be called by every rank in the same order with the same
// shapes (the trainer guarantees it). Failures do not hang: the rendezvous and every collective
// give up after `timeout_seconds` (a rank that cannot reach the store, a peer that died or never
// came) and throw std::runtime_error naming this rank, the world size, the store's address and
// port, and the collective.
#pragma once

#include <torch/types.h>

#include <memory>
#include <string>
#include <vector>

namespace fmea::policy {

struct DistributedOptions {
  int rank = 0;                           // this process, 0 .. world_size - 1 (RANK)
  int world_size = 1;                     // processes in the job (WORLD_SIZE)
  int local_rank = 0;                     // index on this host (LOCAL_RANK); informational
  std::string master_addr = "127.0.0.1";  // host of rank 0's rendezvous store (MASTER_ADDR)
  int master_port = 29500;                // its TCP port (MASTER_PORT)
  // Rendezvous through this file instead of TCP (every rank must see the same file; one job per
  // file). Empty: TCP.
  std::string file_store;
  // Rendezvous and every collective fail after this long.
  double timeout_seconds = 300.0;

  // False with *error naming the field, its value and what is expected.
  bool is_valid(std::string* error) const;
  // "rank 1 of 2 (store 127.0.0.1:29500)", for messages.
  std::string describe() const;
};

// Defaults overridden by RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR, MASTER_PORT where set; a
// value that is not an integer throws std::invalid_argument naming the variable and the value.
DistributedOptions distributed_options_from_environment();

class Communicator {
 public:
  virtual ~Communicator() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;

  // Rank 0's values into `tensors` (contiguous float32 CPU) on every rank; one message.
  virtual void broadcast(const std::vector<torch::Tensor>& tensors) = 0;
  // Each tensor becomes its mean over the ranks (float32 CPU; flattened into one buffer, so one
  // collective however many tensors).
  virtual void allreduce_mean(const std::vector<torch::Tensor>& tensors) = 0;
  // Element-wise sum over the ranks, in place (double precision).
  virtual void allreduce_sum(std::vector<double>* values) = 0;
  // Every rank's bytes, in rank order (lengths may differ).
  virtual std::vector<std::string> allgather(const std::string& bytes) = 0;
  virtual void barrier() = 0;

  // Wall time spent inside collectives since construction (0 for the local communicator).
  virtual double seconds_in_collectives() const = 0;
};

// World size 1: every collective returns its input.
std::shared_ptr<Communicator> local_communicator();

// Validates the options (std::invalid_argument), then for world_size 1 returns the local
// communicator and otherwise performs the rendezvous (blocking until every rank joined or the
// timeout) and returns a Gloo communicator.
std::shared_ptr<Communicator> connect(const DistributedOptions& options);

}  // namespace fmea::policy
