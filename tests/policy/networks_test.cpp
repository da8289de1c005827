#include "fmea/policy/networks.hpp"

#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/presets.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>

namespace fmea::policy {
namespace {

NetworkShape paper_shape(bool tables, int targets) {
  NetworkShape s;
  s.view_channels = 9;
  s.view_size = 9;
  s.agent_features = 12;
  s.num_targets = targets;
  s.use_tables = tables;
  s.cost_critic = true;
  return s;
}

TEST(FmeaLayer, PropagatesLikeTheSemanticsLibrary) {
  const auto t = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  FmeaLayer layer(6, 5, 4);
  layer->set_tables(t, true);
  auto probs = torch::softmax(torch::randn({3, 2, 7}), -1);
  const auto out = layer->forward(probs);
  for (int b = 0; b < 3; ++b) {
    for (int k = 0; k < 2; ++k) {
      semantics::Matrix pc(1, 6);
      for (int c = 0; c < 6; ++c) pc(0, c) = probs[b][k][c + 1].item<float>();
      const auto ref = semantics::forward(t, pc);
      for (int m = 0; m < 5; ++m) {
        EXPECT_NEAR(out.mode_belief[b][k][m].item<float>(), ref.mode_belief(0, m), 1e-5);
      }
      for (int e = 0; e < 4; ++e) {
        EXPECT_NEAR(out.effect_belief[b][k][e].item<float>(), ref.effect_belief(0, e), 1e-5);
      }
      EXPECT_NEAR(out.risk[b][k].item<float>(), ref.risk[0], 1e-5);
      EXPECT_NEAR(out.confidence[b][k].item<float>(), probs[b][k].max().item<float>(), 1e-6);
      // Mode belief sums to P(hazard) = 1 - P(no hazard).
      EXPECT_NEAR(out.mode_belief[b][k].sum().item<float>(), 1 - probs[b][k][0].item<float>(),
                  1e-5);
    }
  }
  layer->set_tables(t, false);
  EXPECT_TRUE(torch::allclose(layer->severity, torch::ones({4})));
}

// The child Sequential `name` of the network (the modules whose function encode() and value()
// compute in their own way).
torch::nn::Sequential child(ActorCritic& net, const std::string& name) {
  return torch::nn::Sequential(
      std::dynamic_pointer_cast<torch::nn::SequentialImpl>(net->named_children()[name]));
}

// paper_shape(true, 5) with the critic on a state grid of 8 channels, height x width.
NetworkShape central_shape(int height, int width, int state_features) {
  NetworkShape s = paper_shape(true, 5);
  s.centralized_critic = true;
  s.state_channels = 8;
  s.state_height = height;
  s.state_width = width;
  s.state_features = state_features;
  return s;
}

// max |a - b| / max(1, max |b|)
double relative_error(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1.0)).item<double>();
}

// encode() against the encoder Sequential run as declared: values and the gradients of every
// encoder parameter, for the paper's 9x9 view (second convolution computed as a linear map) and
// a 5x5 view (padded convolutions, the general path). NCHW and channels-last inputs alike.
TEST(ActorCritic, EncodeComputesTheEncoderSequential) {
  for (int view : {9, 5}) {
    torch::manual_seed(view);
    NetworkShape s = paper_shape(true, 5);
    s.view_size = view;
    ActorCritic net(s);
    auto encoder = child(net, "encoder");
    // Continuous inputs: the two orders of ReLU and max-pool differ only in the gradient where
    // two pooled values tie above 0, which has probability 0 here.
    const auto x = torch::randn({37, 9, view, view});
    const auto g = torch::randn({37, 128});
    auto grads = [&](const torch::Tensor& z) {
      net->zero_grad();
      (z * g).sum().backward();
      std::vector<torch::Tensor> out;
      for (const auto& p : encoder->parameters()) out.push_back(p.grad().clone());
      return out;
    };
    const auto z_ref = encoder->forward(x);
    const auto g_ref = grads(z_ref);
    for (const auto& input : {x, x.contiguous(torch::MemoryFormat::ChannelsLast)}) {
      const auto z = net->encode(input);
      EXPECT_LT(relative_error(z, z_ref), 1e-5) << "view " << view;
      const auto g_new = grads(z);
      ASSERT_EQ(g_new.size(), g_ref.size());
      for (std::size_t i = 0; i < g_ref.size(); ++i) {
        EXPECT_LT(relative_error(g_new[i], g_ref[i]), 1e-4) << "view " << view << " param " << i;
      }
    }
  }
}

// value() splits the critic's first layer into the agent's half and the pooled half; against the
// critic Sequential on the concatenated [x_i, mean of live x_j] input, values and gradients.
TEST(ActorCritic, ValueComputesTheCriticOnTheConcatenatedInput) {
  torch::manual_seed(3);
  ActorCritic net(paper_shape(true, 5));
  auto critic = child(net, "critic");
  const int w = 4, n = 3;
  const auto f_size = net->act(torch::zeros({1, 9, 9, 9}), torch::zeros({1, 12})).features.size(1);
  const auto features = torch::randn({w * n, f_size}, torch::requires_grad());
  const auto alive = torch::tensor({1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0, 1}, torch::kFloat32);
  const auto f = features.view({w, n, -1});
  const auto a = alive.view({w, n, 1});
  const auto pooled = (f * a).sum(1) / a.sum(1).clamp_min(1.0);
  const auto in = torch::cat({f, pooled.unsqueeze(1).expand({w, n, f_size})}, 2).view({w * n, -1});
  const auto v_ref = critic->forward(in).view({w * n});
  const auto gx_ref = torch::autograd::grad({v_ref.sum()}, {features})[0];
  const auto v = net->value(features, alive, n, {}, {});
  const auto gx = torch::autograd::grad({v.sum()}, {features})[0];
  EXPECT_LT(relative_error(v, v_ref), 1e-5);
  EXPECT_LT(relative_error(gx, gx_ref), 1e-5);
}

// view_centre: x carries the view's 3x3 cells around the agent exactly, after z and before the
// agent features.
TEST(ActorCritic, ViewCentreIsTheExactThreeByThreeAroundTheAgent) {
  torch::manual_seed(5);
  NetworkShape s = paper_shape(true, 5);
  s.view_centre = true;
  ActorCritic net(s);
  const auto view = torch::rand({6, 9, 9, 9});
  const auto agent = torch::rand({6, 12});
  const auto out = net->act(view, agent);
  EXPECT_EQ(s.encoding_size(), 128 + 81 + 12);
  const auto centre = out.features.narrow(1, 128, 81);
  const auto expected = view.narrow(2, 3, 3).narrow(3, 3, 3).reshape({6, 81});
  EXPECT_TRUE(torch::equal(centre, expected));
  EXPECT_TRUE(torch::equal(out.features.narrow(1, 128 + 81, 12), agent));
  // Channels-last input (as the update passes it) gives the same centre.
  const auto cl = net->act(view.contiguous(torch::MemoryFormat::ChannelsLast), agent);
  EXPECT_TRUE(torch::equal(cl.features.narrow(1, 128, 81), expected));
}

// The centralized critic: value() equals the critic Sequential on [x_i, g_i, s, state features]
// with s the state encoder's output; it reads the world's state and the agent's own features, not
// the other agents' features, and the cost critic has its own state encoder.
TEST(ActorCritic, CentralizedCriticConditionsOnTheGlobalState) {
  torch::manual_seed(4);
  // Odd and unequal sides: the stride-2 sizes are rounded up.
  NetworkShape s = central_shape(10, 7, 2 + 6 * 3);
  ActorCritic net(s);
  auto critic = child(net, "critic");
  auto encoder = child(net, "critic_state");
  EXPECT_TRUE(net->named_children().contains("cost_critic_state"));
  const int w = 4, n = 3;
  const auto f_size = net->act(torch::zeros({1, 9, 9, 9}), torch::zeros({1, 12})).features.size(1);
  const auto features = torch::randn({w * n, f_size}, torch::requires_grad());
  const auto alive = torch::tensor({1, 1, 0, 1, 1, 1, 0, 0, 0, 1, 0, 1}, torch::kFloat32);
  const auto grid = torch::rand({w, 8, 10, 7});
  const auto state = torch::rand({w, 20});
  const auto shared = torch::cat({encoder->forward(grid), state}, 1);
  const auto in = torch::cat({features.view({w, n, -1}),
                              shared.unsqueeze(1).expand({w, n, shared.size(1)})},
                             2)
                      .view({w * n, -1});
  const auto v_ref = critic->forward(in).view({w * n});
  const auto v = net->value(features, alive, n, grid, state);
  EXPECT_LT(relative_error(v, v_ref), 1e-5);
  const auto gx = torch::autograd::grad({v.sum()}, {features})[0];
  const auto gx_ref = torch::autograd::grad({v_ref.sum()}, {features})[0];
  EXPECT_LT(relative_error(gx, gx_ref), 1e-5);
  // Another agent's features do not move agent 0's value; the world's state does.
  auto other = features.detach().clone();
  other[1] += 1.0;
  EXPECT_FLOAT_EQ(net->value(other, alive, n, grid, state)[0].item<float>(), v[0].item<float>());
  auto grid2 = grid.clone();
  grid2[0][3][5][2] += 1.0;
  EXPECT_NE(net->value(features, alive, n, grid2, state)[0].item<float>(), v[0].item<float>());
  EXPECT_FLOAT_EQ(net->value(features, alive, n, grid2, state)[3].item<float>(),
                  v[3].item<float>());
  // The cost critic is another function of the same inputs.
  EXPECT_FALSE(torch::allclose(net->value(features, alive, n, grid, state, true), v));
}

// state_encoder_channels is the width of the state encoder's first convolution, and the second
// takes it as its input; the rest of the critic keeps its shape.
TEST(ActorCritic, StateEncoderChannelsSetTheFirstStateConvolution) {
  NetworkShape s = central_shape(10, 10, 20);
  for (const int width : {32, 16}) {
    s.state_encoder_channels = width;
    ActorCritic net(s);
    const auto params = child(net, "critic_state")->named_parameters();
    EXPECT_EQ(params["0.weight"].sizes(), (std::vector<int64_t>{width, 8, 3, 3}));
    EXPECT_EQ(params["2.weight"].sizes(), (std::vector<int64_t>{32, width, 3, 3}));
    const auto f_size =
        net->act(torch::zeros({1, 9, 9, 9}), torch::zeros({1, 12})).features.size(1);
    const auto v = net->value(torch::zeros({6, f_size}), torch::ones({6}), 3,
                              torch::rand({2, 8, 10, 10}), torch::rand({2, 20}));
    EXPECT_EQ(v.sizes(), (std::vector<int64_t>{6}));
    EXPECT_TRUE(torch::isfinite(v).all().item<bool>());
  }
}

// The patch state encoder: one 4x4 stride-4 convolution over a grid padded to a multiple of 4,
// so a 10x10 grid is 3x3 patches and its last row and column still reach the value (the padding
// drops nothing); the strided encoder sees them too.
TEST(ActorCritic, PatchStateEncoderCoversEveryCellOfTheGrid) {
  torch::manual_seed(5);
  NetworkShape s = central_shape(10, 10, 20);
  for (const bool patch : {true, false}) {
    SCOPED_TRACE(patch ? "patch" : "strided");
    s.patch_state_encoder = patch;
    ActorCritic net(s);
    const auto params = child(net, "critic_state")->named_parameters();
    if (patch) {
      EXPECT_EQ(params["0.weight"].sizes(), (std::vector<int64_t>{32, 8, 4, 4}));
      EXPECT_EQ(params["3.weight"].sizes(), (std::vector<int64_t>{128, 32 * 3 * 3}));
    } else {
      EXPECT_EQ(params["0.weight"].sizes(), (std::vector<int64_t>{32, 8, 3, 3}));
    }
    const auto f_size =
        net->act(torch::zeros({1, 9, 9, 9}), torch::zeros({1, 12})).features.size(1);
    const auto features = torch::rand({3, f_size});
    const auto grid = torch::rand({1, 8, 10, 10});
    const auto state = torch::rand({1, 20});
    const auto v = net->value(features, torch::ones({3}), 3, grid, state);
    auto corner = grid.clone();
    corner[0][2][9][9] += 1.0;  // the bottom-right cell, in the padded patch
    EXPECT_FALSE(torch::allclose(net->value(features, torch::ones({3}), 3, corner, state), v));
  }
}

// The GRU actor: L steps of S streams in one call (as the update runs chunks) equal L one-step
// calls that thread the state (as the rollout runs), with the reset where an episode starts;
// the state changes the action logits.
TEST(ActorCritic, GruActorRunsSequencesAsStepsAndResetsAtEpisodeStarts) {
  torch::manual_seed(9);
  NetworkShape s = paper_shape(true, 5);
  s.actor_gru = true;
  ActorCritic net(s);
  const int L = 4, S = 3, H = s.hidden;
  const auto view = torch::rand({L * S, 9, 9, 9});
  const auto agent = torch::rand({L * S, 12});
  const auto h0 = torch::randn({S, H});
  auto starts = torch::zeros({L * S});
  starts[2 * S + 1] = 1.0;  // stream 1 begins an episode at step 2
  const auto all = net->act(view, agent, h0, starts);
  ASSERT_EQ(all.hidden.sizes(), (std::vector<int64_t>{S, H}));
  ASSERT_EQ(all.action_logits.sizes(), (std::vector<int64_t>{L * S, 5}));
  auto h = h0;
  for (int t = 0; t < L; ++t) {
    const auto rows = torch::arange(t * S, (t + 1) * S);
    h = h * (1.0 - starts.index_select(0, rows)).unsqueeze(1);
    const auto one = net->act(view.index_select(0, rows), agent.index_select(0, rows), h);
    EXPECT_LT(relative_error(one.action_logits, all.action_logits.index_select(0, rows)), 1e-5)
        << "step " << t;
    h = one.hidden;
  }
  EXPECT_LT(relative_error(h, all.hidden), 1e-5);
  // The state matters, and the reset makes stream 1's step 2 as from a zero state.
  const auto zero_state = net->act(view, agent, torch::zeros({S, H}), starts);
  EXPECT_GT((zero_state.action_logits - all.action_logits).abs().max().item<double>(), 1e-4);
  EXPECT_GT((zero_state.hidden - all.hidden).abs().max().item<double>(), 1e-3);
  auto no_reset = net->act(view, agent, h0);
  EXPECT_GT((no_reset.hidden - all.hidden).abs().select(0, 1).max().item<double>(), 1e-4);
  EXPECT_LT((no_reset.hidden - all.hidden).abs().select(0, 0).max().item<double>(), 1e-6);
  // The critics' features do not depend on the actor's state.
  EXPECT_TRUE(torch::equal(zero_state.features, all.features));
}

TEST(SoftmaxLast, EqualsTorchSoftmaxOverTheLastDimension) {
  torch::manual_seed(5);
  for (const auto& sizes : std::vector<std::vector<int64_t>>{{64, 5}, {8, 5, 7}, {6, 40}, {7}}) {
    const auto x = torch::randn(sizes, torch::requires_grad());
    const auto g = torch::randn(sizes);
    const auto ref = torch::log_softmax(x, -1);
    const auto got = log_softmax_last(x);
    ASSERT_EQ(got.sizes(), ref.sizes());
    EXPECT_LT(relative_error(got, ref), 1e-6);
    EXPECT_LT(relative_error(softmax_last(x), torch::softmax(x, -1)), 1e-6);
    const auto g_ref = torch::autograd::grad({(ref * g).sum()}, {x})[0];
    const auto g_got = torch::autograd::grad({(got * g).sum()}, {x})[0];
    EXPECT_LT(relative_error(g_got, g_ref), 1e-6);
  }
}

TEST(ActorCritic, ShapesForEveryConfiguration) {
  for (bool tables : {true, false}) {
    for (int targets : {5, 1}) {
      for (bool context : {true, false}) {
        auto s = paper_shape(tables, targets);
        s.use_context = context;
        ActorCritic net(s);
        const int w = 3, n = 4;
        auto view = torch::rand({w * n, 9, 9, 9});
        auto agent = torch::rand({w * n, 12});
        auto out = net->act(view, agent);
        EXPECT_EQ(out.action_logits.sizes(), (std::vector<int64_t>{w * n, 5}));
        EXPECT_EQ(out.cause_logits.sizes(), (std::vector<int64_t>{w * n, targets, 7}));
        EXPECT_EQ(out.risk.sizes(), (std::vector<int64_t>{w * n, targets}));
        EXPECT_EQ(out.features.size(1), 128 + 12 + s.context_size());
        auto alive = torch::ones({w * n});
        EXPECT_EQ(net->value(out.features, alive, n, {}, {}).sizes(),
                  (std::vector<int64_t>{w * n}));
        EXPECT_EQ(net->value(out.features, alive, n, {}, {}, true).sizes(),
                  (std::vector<int64_t>{w * n}));
      }
    }
  }
}

TEST(ActorCritic, CriticPoolsOnlyLiveAgentsOfTheSameWorld) {
  ActorCritic net(paper_shape(true, 5));
  const int n = 3;
  auto f = torch::rand({2 * n, net->act(torch::rand({1, 9, 9, 9}), torch::rand({1, 12}))
                                   .features.size(1)});
  auto alive = torch::tensor({1.0f, 1.0f, 0.0f, 1.0f, 1.0f, 1.0f});
  const auto v1 = net->value(f, alive, n, {}, {});
  // Changing the dead agent's features, or the other world's, leaves world 0's live values alone.
  auto g = f.clone();
  g[2] = torch::rand({f.size(1)}) * 10;
  const auto v2 = net->value(g, alive, n, {}, {});
  EXPECT_NEAR(v1[0].item<float>(), v2[0].item<float>(), 1e-6);
  EXPECT_NEAR(v1[1].item<float>(), v2[1].item<float>(), 1e-6);
  auto h = f.clone();
  h[4] = torch::rand({f.size(1)}) * 10;
  const auto v3 = net->value(h, alive, n, {}, {});
  EXPECT_NEAR(v1[0].item<float>(), v3[0].item<float>(), 1e-6);
  EXPECT_GT((v1[3] - v3[3]).abs().item<float>(), 1e-6);  // world 1 does change
}

TEST(ActorCritic, ContextIsDetachedFromTheCauseHeadUnlessAsked) {
  for (bool grad : {false, true}) {
    auto s = paper_shape(true, 5);
    s.context_grad = grad;
    ActorCritic net(s);
    auto out = net->act(torch::rand({4, 9, 9, 9}), torch::rand({4, 12}));
    out.action_logits.sum().backward();
    bool head_grad = false;
    for (const auto& p : net->named_parameters()) {
      if (p.key().rfind("cause_head", 0) == 0 && p.value().grad().defined() &&
          p.value().grad().abs().sum().item<float>() > 0) {
        head_grad = true;
      }
    }
    EXPECT_EQ(head_grad, grad);
  }
}

TEST(FmeaLayer, CauseRiskIsEachCausesExpectedSeverity) {
  const auto t = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  FmeaLayer layer(6, 5, 4);
  layer->set_tables(t, true);
  const auto w = t.cause_severity();
  const auto risk = layer->cause_risk();
  ASSERT_EQ(risk.size(0), 6);
  for (int c = 0; c < 6; ++c) EXPECT_NEAR(risk[c].item<float>(), w[c], 1e-6) << "cause " << c;
  layer->set_tables(t, false);  // severities 1: each row of P(M|C) P(E|M) sums to 1
  EXPECT_TRUE(torch::allclose(layer->cause_risk(), torch::ones({6})));
}

// A PolicyOutput whose cause beliefs are `probs` [B, T, |C| + 1], with the risk the network's
// FMEA layer gives them (or P(hazard) without tables), as act() computes it.
PolicyOutput with_beliefs(ActorCritic& net, const torch::Tensor& probs) {
  PolicyOutput out;
  out.cause_log_probs = probs.log();
  out.risk = net->shape().use_tables ? net->fmea->forward(probs).risk : 1.0 - probs.select(-1, 0);
  return out;
}

// The shaping's excess over the cheapest cause: 0 for a safe cell and for the cheapest cause,
// w_c - min w for cause c, linear in the belief; which cause is free follows the tables.
TEST(ActorCritic, RiskAboveCheapestCauseChargesOnlyTheExcess) {
  ActorCritic net(paper_shape(true, 1));
  // Rows: no hazard, each of the 6 causes, then a mixture of "no hazard" and two causes.
  auto probs = torch::full({8, 1, 7}, 1e-12);
  for (int r = 0; r < 7; ++r) probs[r][0][r] = 1.0;
  probs[7][0][0] = 0.5;
  probs[7][0][1] = 0.2;  // slippery_terrain
  probs[7][0][3] = 0.3;  // obstacle_dense_corridor
  for (const char* name : {"paper-true", "paper-misspecified"}) {
    SCOPED_TRACE(name);
    const auto t = semantics::tables_from_graph(semantics::load_preset(name));
    net->fmea->set_tables(t, true);
    const auto w = t.cause_severity();
    const double cheapest = w.minCoeff();
    const auto excess = net->risk_above_cheapest_cause(with_beliefs(net, probs));
    ASSERT_EQ(excess.sizes(), (std::vector<std::int64_t>{8, 1}));
    EXPECT_NEAR(excess[0][0].item<float>(), 0.0, 1e-6);
    for (int c = 0; c < 6; ++c) {
      EXPECT_NEAR(excess[c + 1][0].item<float>(), w[c] - cheapest, 1e-5) << "cause " << c;
    }
    EXPECT_NEAR(excess[7][0].item<float>(), 0.2 * (w[0] - cheapest) + 0.3 * (w[2] - cheapest),
                1e-5);
  }
  // The truth's cheapest cause is slippery terrain (free there); the prior overrates it, so
  // under the prior it is charged and low visibility is free.
  const auto truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const auto prior = semantics::tables_from_graph(semantics::load_preset("paper-misspecified"));
  net->fmea->set_tables(truth, true);
  const auto under_truth = net->risk_above_cheapest_cause(with_beliefs(net, probs));
  net->fmea->set_tables(prior, true);
  const auto under_prior = net->risk_above_cheapest_cause(with_beliefs(net, probs));
  EXPECT_NEAR(under_truth[1][0].item<float>(), 0.0, 1e-6);
  EXPECT_GT(under_prior[1][0].item<float>(), 0.05);
  EXPECT_NEAR(under_prior[4][0].item<float>(), 0.0, 1e-6);
  EXPECT_GT(under_truth[3][0].item<float>(), 0.25);  // the corridor: the truth's worst cause
  // Without tables every hazard is alike, and nothing is charged.
  ActorCritic plain(paper_shape(false, 1));
  EXPECT_TRUE(torch::allclose(plain->risk_above_cheapest_cause(with_beliefs(plain, probs)),
                              torch::zeros({8, 1}), 0.0, 1e-6));
}

TEST(ActorCritic, TablesAreBuffersNotParameters) {
  ActorCritic net(paper_shape(true, 5));
  for (const auto& p : net->named_parameters()) {
    EXPECT_EQ(p.key().find("fmea"), std::string::npos) << p.key();
  }
  bool found = false;
  for (const auto& b : net->named_buffers()) found = found || b.key() == "fmea.w_cm";
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace fmea::policy
