// A short FMEA-Net training run through the library API: a 10x10 world with two agents, the
// expert's mis-specified prior, online calibration from the world's diagnostic events, then the
// frozen policy on the PM suite. Writes its logs to ./train-example/.
#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/inference.hpp"

#include <iostream>

int main() {
  using namespace fmea;
  policy::TrainConfig config;
  policy::apply_method(&config, "fmea-net");
  config.width = 10;
  config.height = 10;
  config.num_agents = 2;
  config.r_obs = 2;  // 5x5 views on a small map
  config.t_max = 100;
  config.num_envs = 8;
  config.rollout_steps = 32;
  config.actor_lr = 1e-3;
  config.minibatch = 128;
  config.epochs = 4;
  config.total_agent_steps = 40'000;
  config.out = "train-example";

  policy::Trainer trainer(config);
  const auto last = trainer.train();
  std::cout << "trained " << trainer.agent_steps() << " agent-steps: safe coverage "
            << last.safe_coverage << ", violations " << last.violations << "\n\n"
            << "tables after online calibration:\n"
            << semantics::format_tables(trainer.semantics().current()) << "\n";

  policy::EvalOptions eval;
  eval.suite = "PM";
  const auto result = policy::evaluate(trainer.network(), trainer.config(),
                                       trainer.semantics().current(), eval);
  std::cout << "PM suite: safe coverage " << result.safe_coverage.mean << " +- "
            << result.safe_coverage.std << " %, violations " << result.violations.mean
            << ", true risk " << result.true_risk.mean << "\n";
  return 0;
}
