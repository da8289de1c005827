// A trained actor as TorchScript, for PyTorch users: `torch.jit.load("actor.pt")` in Python (or
// torch::jit::load in C++) gives a module that computes what ActorCritic::act computes for the
// actor, with no fmeanet code:
//
//   feedforward actor:  forward(view, features) -> (logits, cause_probs, risk)
//   GRU actor:          forward(view, features, hidden) -> (logits, cause_probs, risk, hidden)
//
//   view         float32 [B, C, V, V]   the agents' observations (VecEnv::observations rows)
//   features     float32 [B, F]         their features (VecEnv::features rows)
//   hidden       float32 [B, H]         the GRU state before this step (zeros where an episode
//                                       begins); the returned one is the state after it
//   logits       float32 [B, 5]         action logits (up, down, left, right, stay)
//   cause_probs  float32 [B, T, |C|+1]  the cause head's beliefs per target (class 0: no hazard)
//   risk         float32 [B, T]         rho per target (tables), or P(hazard) without tables
//
// With several actor heads (MACPO) the rows are b * N + i and row i of each world uses head i,
// so B must be a multiple of N. The module holds copies of the actor's parameters and of the
// FMEA layer's tables as they are in `net` (a checkpoint's: its current, calibrated tables); the
// critics are not exported. Its code is generated for the network's shape (NetworkShape) and
// computes the plain form of the encoder (networks.cpp computes the same function in a faster
// arrangement), so outputs agree with act() to float rounding (tests/policy/export_test.cpp).
#pragma once

#include "fmea/policy/networks.hpp"

#include <string>

namespace torch::jit {
struct Module;
}

namespace fmea::policy {

// The actor of `net` as a TorchScript module (the contract above).
torch::jit::Module actor_script(ActorCritic& net);
// The TorchScript source of that module's forward, generated from the network's modules.
std::string actor_script_source(ActorCritic& net);
// Saves actor_script(net) to `path` (through a temporary renamed into place: never half a file).
// Throws std::runtime_error naming the file if it cannot be written.
void export_torchscript(ActorCritic& net, const std::string& path);

}  // namespace fmea::policy
