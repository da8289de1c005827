// The world the trainer and data-parallel tests train in, small enough for seconds per run:
// 10x10, two agents, 5x5 views, 80-step episodes, 32-step rollouts, minibatch 128, one thread,
// a checkpoint only at the end. Each test sets the rest (worlds, epochs, widths, seed, out).
#pragma once

#include "fmea/policy/config.hpp"

#include <string>

namespace fmea::policy {

inline TrainConfig tiny_world(const std::string& method) {
  TrainConfig c;
  apply_method(&c, method);
  c.width = 10;
  c.height = 10;
  c.num_agents = 2;
  c.r_obs = 2;
  c.r_com = 3;
  c.t_max = 80;
  c.rollout_steps = 32;
  c.minibatch = 128;
  c.threads = 1;
  c.checkpoint_every = 0;
  return c;
}

}  // namespace fmea::policy
