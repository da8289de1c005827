// One full PPO update of the default FMEA-Net actor-critic on a synthetic batch, timed: the C++
// half of bench/compare_pytorch.py, which builds the same network and update in PyTorch.
//
// Trainer::update is private and reads the rollout that collect() filled, so it cannot take an
// external batch; this program repeats its loss and minibatch loop with the public pieces the
// trainer uses (ActorCritic::act/value, clipped_policy_loss, clipped_value_loss, masked_mean,
// normalize_masked, log_softmax_last, FlatAdam), its layout (views channels-last), its Adam
// parameter groups (critic lr on `critic*`, actor lr elsewhere) and
// its defaults (method fmea-net: 5 epochs, minibatch 1024 = 204 world steps x 5 agents, clip 0.2,
// value clip 0.2, value coef 0.5, entropy coef 0.01, cause coef 1, grad-norm 0.5). GAE and value
// normalization are plain C++ loops outside LibTorch and are not timed.
//
//   update_bench [--threads N] [--updates K] [--seed S] [--json PATH]
// prints the parameter count and, per timed update, seconds and samples/s (samples = batch rows).
#include "fmea/policy/config.hpp"
#include "fmea/policy/flat_adam.hpp"
#include "fmea/policy/networks.hpp"
#include "fmea/policy/ppo.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/tables.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <malloc.h>
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <numeric>
#include <random>
#include <vector>

namespace {

using namespace fmea::policy;

constexpr int kWorlds = 16, kSteps = 128, kAgents = 5, kTargets = 5, kClasses = 7;
constexpr int kChannels = 9, kView = 9, kFeatures = 15;

struct Batch {
  // Rows grouped by world step, as in the trainer: row s holds the N agents of one world step.
  torch::Tensor view, feats, action, old_log_prob, advantage, returns, old_value, alive, labels;
};

Batch make_batch(std::uint64_t seed) {
  torch::manual_seed(seed);
  const int S = kWorlds * kSteps;
  Batch b;
  // The same views as compare_pytorch.py's, kept channels-last as Trainer::update keeps them.
  b.view = torch::bernoulli(torch::full({S, kAgents * kChannels * kView * kView}, 0.2))
               .view({S * kAgents, kChannels, kView, kView})
               .permute({0, 2, 3, 1})
               .contiguous()
               .view({S, -1});
  b.feats = torch::rand({S, kAgents * kFeatures});
  b.action = torch::randint(0, 5, {S, kAgents}, torch::kInt64);
  b.old_log_prob = std::log(0.2) + 0.05 * torch::randn({S, kAgents});
  b.advantage = torch::randn({S, kAgents});
  b.returns = torch::randn({S, kAgents});
  b.old_value = 0.1 * torch::randn({S, kAgents});
  b.alive = torch::bernoulli(torch::full({S, kAgents}, 0.95));
  b.labels = torch::randint(0, kClasses, {S, kAgents * kTargets}, torch::kInt64);
  return b;
}

struct Update {
  ActorCritic net{nullptr};
  std::unique_ptr<FlatAdam> optimizer;
  TrainConfig config;
  std::mt19937_64 rng;
};

Update make_update(std::uint64_t seed) {
  Update u;
  NetworkShape s;
  s.view_channels = kChannels;
  s.view_size = kView;
  s.agent_features = kFeatures;
  s.num_targets = kTargets;
  u.net = ActorCritic(s);
  u.net->fmea->set_tables(fmea::semantics::tables_from_graph(
                              fmea::semantics::load_graph_or_preset(u.config.prior_graph)),
                          true);
  std::vector<torch::Tensor> actor_params, critic_params;
  for (const auto& p : u.net->named_parameters()) {
    (p.key().rfind("critic", 0) == 0 ? critic_params : actor_params).push_back(p.value());
  }
  u.optimizer = std::make_unique<FlatAdam>(std::vector<FlatAdam::Group>{
      {actor_params, u.config.actor_lr}, {critic_params, u.config.critic_lr}});
  u.rng.seed(seed);
  return u;
}

// One minibatch step on world steps idx: the trainer's loss, backward, clip, Adam; the same
// .item() reads of the logged terms.
double step(Update& u, const Batch& b, const torch::Tensor& advantage, const torch::Tensor& idx) {
  const auto& c = u.config;
  const auto m = idx.size(0);
  const auto n = m * kAgents;
  // Channels-last rows, as Trainer::update keeps them (one transposing copy per update).
  const auto view = b.view.index_select(0, idx).view({n, kView, kView, kChannels}).permute(
      {0, 3, 1, 2});
  const auto feats = b.feats.index_select(0, idx).view({n, kFeatures});
  const auto act = b.action.index_select(0, idx).view({n});
  const auto old_lp = b.old_log_prob.index_select(0, idx).view({n});
  const auto adv = advantage.index_select(0, idx).view({n});
  const auto ret = b.returns.index_select(0, idx).view({n});
  const auto old_v = b.old_value.index_select(0, idx).view({n});
  const auto mask = b.alive.index_select(0, idx).view({n});
  const auto labels = b.labels.index_select(0, idx).view({n, kTargets});

  auto out = u.net->act(view, feats);
  const auto logp_all = log_softmax_last(out.action_logits);
  const auto new_lp = logp_all.gather(1, act.unsqueeze(1)).squeeze(1);
  const auto entropy = -(logp_all.exp() * logp_all).sum(1);
  const auto terms = clipped_policy_loss(new_lp, old_lp, adv, mask, c.clip);
  const auto value = u.net->value(out.features, mask, kAgents, {}, {});
  const auto v_loss = clipped_value_loss(value, old_v, ret, mask, c.value_clip);
  const auto ce = -out.cause_log_probs.gather(2, labels.unsqueeze(2)).squeeze(2).mean(1);
  const auto cause_loss = masked_mean(ce, mask);
  const auto ent_mean = masked_mean(entropy, mask);
  const auto loss = c.value_coef * v_loss + c.cause_loss_coef * cause_loss + terms.loss -
                    c.entropy_coef * ent_mean;
  u.optimizer->zero_grad();
  loss.backward();
  u.optimizer->gather_gradients();
  u.optimizer->clip_gathered_norm(c.max_grad_norm);
  u.optimizer->step();

  torch::NoGradGuard no_grad;
  double sink = terms.loss.item<double>() + v_loss.item<double>() + ent_mean.item<double>() +
                cause_loss.item<double>() + terms.approx_kl.item<double>() +
                terms.clip_fraction.item<double>();
  const auto pred = out.cause_logits.argmax(-1);
  sink += masked_mean((pred == labels).to(torch::kFloat32).mean(1), mask).item<double>();
  return sink;
}

// One full update: advantage normalization, then epochs x shuffled minibatches of world steps.
int update(Update& u, const Batch& b) {
  const int S = kWorlds * kSteps;
  const int steps_per_batch = std::max(1, u.config.minibatch / kAgents);
  const auto advantage =
      normalize_masked(b.advantage.view({-1}), b.alive.reshape({-1})).view({S, kAgents});
  int minibatches = 0;
  for (int epoch = 0; epoch < u.config.epochs; ++epoch) {
    std::vector<std::int64_t> order(S);
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), u.rng);
    for (int start = 0; start < S; start += steps_per_batch) {
      const int m = std::min(steps_per_batch, S - start);
      step(u, b, advantage, torch::from_blob(order.data() + start, {m}, torch::kInt64));
      ++minibatches;
    }
  }
  return minibatches;
}

std::string machine() {
  utsname u{};
  uname(&u);
  std::ifstream cpu("/proc/cpuinfo");
  std::string line, model;
  while (std::getline(cpu, line)) {
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  }
  return std::string(u.nodename) + " " + u.machine + " " + model;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"One PPO update of the default FMEA-Net actor-critic, timed"};
  int threads = 2, updates = 1;
  std::uint64_t seed = 1;
  std::string json_path;
  app.add_option("--threads", threads, "LibTorch intra-op threads")->check(CLI::PositiveNumber);
  app.add_option("--updates", updates, "timed updates after one warm-up minibatch")
      ->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "seed of the batch, the init and the shuffles");
  app.add_option("--json", json_path, "write the result here too");
  CLI11_PARSE(app, argc, argv);

  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 512 << 20);
  torch::set_num_threads(threads);

  const Batch batch = make_batch(seed);
  Update u = make_update(seed);
  std::int64_t parameters = 0;
  for (const auto& p : u.net->parameters()) parameters += p.numel();
  const std::int64_t samples = batch.alive.numel();

  // Warm-up: Adam state, oneDNN primitives for the full and the last (short) minibatch shape.
  const int S = kWorlds * kSteps;
  const int spb = u.config.minibatch / kAgents;
  const auto adv = normalize_masked(batch.advantage.view({-1}), batch.alive.reshape({-1}))
                       .view({S, kAgents});
  step(u, batch, adv, torch::arange(spb, torch::kInt64));
  step(u, batch, adv, torch::arange(S % spb == 0 ? spb : S % spb, torch::kInt64));

  std::vector<double> seconds;
  int minibatches = 0;
  for (int i = 0; i < updates; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    minibatches = update(u, batch);
    seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::vector<double> rates;
  for (double s : seconds) rates.push_back(static_cast<double>(samples) / s);

  nlohmann::json j = {{"impl", "libtorch-cpp"},
                      {"torch_version", TORCH_VERSION},
                      {"machine", machine()},
                      {"threads", threads},
                      {"parameters", parameters},
                      {"samples", samples},
                      {"epochs", u.config.epochs},
                      {"minibatches", minibatches},
                      {"minibatch_rows", spb * kAgents},
                      {"seconds", seconds},
                      {"samples_per_second", rates}};
  std::cout << j.dump() << "\n";
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    if (!f) {
      std::cerr << "update_bench: cannot write " << json_path << "\n";
      return 1;
    }
    f << j.dump(2) << "\n";
  }
  return 0;
}
