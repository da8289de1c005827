// Internal: the data-parallel pieces of the trainer (docs/training.md, "Several processes").
// With a communicator of size 1 none of these is called; the trainer keeps its one-process code.
#pragma once

#include "fmea/policy/distributed.hpp"
#include "fmea/policy/ppo.hpp"
#include "fmea/semantics/events.hpp"

#include <torch/types.h>
#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace fmea::policy::internal {

// The diagnostic events of one rollout, step by step.
struct RolloutEvents {
  std::vector<semantics::Event> events;
  std::vector<std::size_t> step_end;  // events of step t: [step_end[t-1], step_end[t])

  void clear() {
    events.clear();
    step_end.clear();
  }
  void add_step(std::span<const semantics::Event> step) {
    events.insert(events.end(), step.begin(), step.end());
    step_end.push_back(events.size());
  }
};

// Every rank's events merged step by step, ranks in order within a step: the order in which one
// process stepping all ranks' worlds (rank 0's first) would have seen them. Identical on every
// rank. All ranks must have recorded the same number of steps.
std::vector<semantics::Event> gather_events(Communicator& comm, const RolloutEvents& mine);

// normalize_masked (ppo.hpp) with the mean and standard deviation over every rank's masked
// entries (two-pass, like the one-process version).
torch::Tensor normalize_masked_global(Communicator& comm, const torch::Tensor& x,
                                      const torch::Tensor& mask);

// ValueNormalizer::update with every rank's masked entries as one batch (two-pass mean and M2,
// then the same merge), so every rank's normalizer stays identical.
void update_normalizer_global(Communicator& comm, ValueNormalizer* normalizer, const float* x,
                              const float* mask, std::int64_t n);

// Throws std::invalid_argument unless every rank's config (JSON) equals rank 0's, except `out`
// and `threads`, which may differ per host; names the first key that differs and both values.
void check_same_config(Communicator& comm, const nlohmann::json& config);

}  // namespace fmea::policy::internal
