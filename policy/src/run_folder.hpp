// The run folder's claim (run_log.cpp), shared by Trainer::train and Trainer::resume for training.
#pragma once

#include "fmea/policy/config.hpp"
#include "fmea/policy/distributed.hpp"

#include <exception>
#include <string>

namespace fmea::policy::internal {

// What the folder's lock file records of a training run: "training run (fmea-net, seed 3)".
std::string lock_holder(const TrainConfig& config);

// Rank 0's `failure` (or none) thrown on every rank: rank 0 rethrows its own exception, the others
// a std::runtime_error "rank 0 could not <what>: <its message>". One collective when data
// parallel (every rank calls it), so that a refusal on rank 0 ends every rank at once instead of
// leaving them waiting in the next collective until their timeout.
void throw_on_every_rank(Communicator& comm, std::exception_ptr failure, const std::string& what);

}  // namespace fmea::policy::internal
