#include "fmea/policy/networks.hpp"

#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/linear.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/linear.h>

#include <cassert>

namespace fmea::policy {
namespace {

namespace nn = torch::nn;

// The patch state encoder's patch side, and how many patches cover n cells.
constexpr int kPatch = 4;
int patches(int n) { return (n + kPatch - 1) / kPatch; }

nn::Sequential mlp(int in, int hidden, int layers, int out) {
  nn::Sequential s;
  int width = in;
  for (int i = 0; i < layers; ++i) {
    s->push_back(nn::Linear(width, hidden));
    s->push_back(nn::ReLU());
    width = hidden;
  }
  s->push_back(nn::Linear(width, out));
  return s;
}

torch::Tensor to_tensor(const semantics::Matrix& m) {
  auto t = torch::empty({m.rows(), m.cols()}, torch::kFloat32);
  auto a = t.accessor<float, 2>();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) a[r][c] = static_cast<float>(m(r, c));
  }
  return t;
}

// The softmax `f` over the last dimension of x, reduced as dimension 0 of a transposed copy when
// that dimension is short (see networks.hpp).
template <typename F>
torch::Tensor over_last(const torch::Tensor& x, F f) {
  const auto d = x.size(-1);
  if (d >= 16 || x.dim() < 2) return f(x, -1);
  return f(x.reshape({-1, d}).t().contiguous(), 0).t().view(x.sizes());
}

}  // namespace

torch::Tensor log_softmax_last(const torch::Tensor& x) {
  return over_last(x, [](const torch::Tensor& t, int64_t d) { return torch::log_softmax(t, d); });
}

torch::Tensor softmax_last(const torch::Tensor& x) {
  return over_last(x, [](const torch::Tensor& t, int64_t d) { return torch::softmax(t, d); });
}

int NetworkShape::encoding_size() const {
  return 128 + (view_centre ? 9 * view_channels : 0) + agent_features;
}

int NetworkShape::context_size() const {
  if (!use_context) return 0;
  const int per_target = use_tables ? num_modes + num_effects + 2 : num_causes + 1 + 1;
  return num_targets * per_target;
}

FmeaLayerImpl::FmeaLayerImpl(int num_causes, int num_modes, int num_effects) {
  w_cm = register_buffer("w_cm", torch::zeros({num_causes, num_modes}));
  w_me = register_buffer("w_me", torch::zeros({num_modes, num_effects}));
  severity = register_buffer("severity", torch::zeros({num_effects}));
}

void FmeaLayerImpl::set_tables(const semantics::Tables& tables, bool severity_weights) {
  assert(tables.num_causes() == w_cm.size(0) && tables.num_modes() == w_cm.size(1) &&
         tables.num_effects() == w_me.size(1));
  torch::NoGradGuard no_grad;
  w_cm.copy_(to_tensor(tables.w_cm));
  w_me.copy_(to_tensor(tables.w_me));
  if (severity_weights) {
    severity.copy_(to_tensor(tables.severity.transpose()).view({-1}));
  } else {
    severity.fill_(1.0);
  }
}

FmeaOutput FmeaLayerImpl::forward(const torch::Tensor& cause_probs) const {
  FmeaOutput out;
  out.cause_probs = cause_probs;
  const auto p_c = cause_probs.narrow(-1, 1, cause_probs.size(-1) - 1);
  out.mode_belief = torch::matmul(p_c, w_cm);
  out.effect_belief = torch::matmul(out.mode_belief, w_me);
  out.risk = torch::matmul(out.effect_belief, severity);
  out.confidence = std::get<0>(cause_probs.max(-1));
  return out;
}

torch::Tensor FmeaLayerImpl::cause_risk() const {
  return torch::matmul(w_cm, torch::matmul(w_me, severity));
}

ActorCriticImpl::ActorCriticImpl(const NetworkShape& s) : shape_(s) {
  // The paper's valid 3x3 convolutions (9x9 view -> 7x7 -> pool 3x3 -> 1x1 x 64). Views smaller
  // than 8x8 would vanish that way, so they get padded convolutions instead.
  const int pad = s.view_size >= 8 ? 0 : 1;
  const int after_pool = (s.view_size - 2 + 2 * pad) / 2;
  const int side = after_pool - 2 + 2 * pad;
  assert(side >= 1 && "view too small for the encoder");
  encoder_out_ = 128;
  conv2_is_linear_ = pad == 0 && side == 1;
  used_input_ = pad == 0 ? 2 * after_pool + 2 : s.view_size;
  encoder = register_module(
      "encoder",
      nn::Sequential(nn::Conv2d(nn::Conv2dOptions(s.view_channels, 32, 3).padding(pad)),
                     nn::ReLU(), nn::MaxPool2d(nn::MaxPool2dOptions(2)),
                     nn::Conv2d(nn::Conv2dOptions(32, 64, 3).padding(pad)), nn::ReLU(),
                     nn::Flatten(), nn::Linear(64 * side * side, encoder_out_), nn::ReLU()));
  assert(!s.view_centre || s.view_size >= 3);
  const int x_size = s.encoding_size();
  cause_head = register_module(
      "cause_head", nn::Sequential(nn::Linear(x_size, 64), nn::ReLU(),
                                   nn::Linear(64, s.num_targets * (s.num_causes + 1))));
  fmea = register_module("fmea", FmeaLayer(s.num_causes, s.num_modes, s.num_effects));
  const int f_size = x_size + s.context_size();
  assert(s.actor_heads >= 1);
  assert(!s.actor_gru || s.actor_heads == 1);
  if (s.actor_gru) {
    actor_in_ = register_module(
        "actor_in", nn::Sequential(nn::Linear(f_size, s.hidden), nn::ReLU()));
    actor_gru_ = register_module("actor_gru", nn::GRUCell(s.hidden, s.hidden));
    actors_.push_back(register_module("actor", mlp(s.hidden, s.hidden, 2, s.num_actions)));
  } else {
    for (int i = 0; i < s.actor_heads; ++i) {
      actors_.push_back(register_module(s.actor_heads == 1 ? std::string("actor")
                                                           : "actor" + std::to_string(i),
                                        mlp(f_size, s.hidden, 3, s.num_actions)));
    }
  }
  int critic_in = 2 * f_size;
  if (s.centralized_critic) {
    assert(s.state_channels > 0 && s.state_height > 0 && s.state_width > 0);
    const int c1 = s.state_encoder_channels;
    assert(c1 >= 1);
    // Downsampling from the first layer (4x4 patches, or stride 2): a full-resolution first
    // convolution cost as much as all the agents' encoders together and halved training speed
    // on 20x20 (docs/training.md).
    auto state_encoder = [&] {
      if (s.patch_state_encoder) {
        const int cells = patches(s.state_height) * patches(s.state_width);
        return nn::Sequential(
            nn::Conv2d(nn::Conv2dOptions(s.state_channels, c1, kPatch).stride(kPatch)),
            nn::ReLU(), nn::Flatten(), nn::Linear(c1 * cells, 128), nn::ReLU());
      }
      const auto halve = [](int n) { return (n + 1) / 2; };  // 3x3, stride 2, padding 1
      const int cells = halve(halve(s.state_height)) * halve(halve(s.state_width));
      return nn::Sequential(
          nn::Conv2d(nn::Conv2dOptions(s.state_channels, c1, 3).stride(2).padding(1)),
          nn::ReLU(), nn::Conv2d(nn::Conv2dOptions(c1, 32, 3).stride(2).padding(1)), nn::ReLU(),
          nn::Flatten(), nn::Linear(32 * cells, 128), nn::ReLU());
    };
    critic_state = register_module("critic_state", state_encoder());
    if (s.cost_critic) cost_critic_state = register_module("cost_critic_state", state_encoder());
    critic_in = f_size + 128 + s.state_features;
  }
  critic = register_module("critic", mlp(critic_in, s.hidden, 3, 1));
  if (s.cost_critic) cost_critic = register_module("cost_critic", mlp(critic_in, s.hidden, 3, 1));
  // Small initial action logits: a near-uniform first policy, as in common PPO practice.
  torch::NoGradGuard no_grad;
  for (auto& actor : actors_) {
    auto last = actor->ptr<nn::LinearImpl>(actor->size() - 1);
    last->weight.mul_(0.01);
    last->bias.zero_();
  }
}

torch::Tensor ActorCriticImpl::gru_logits(const torch::Tensor& features, torch::Tensor hidden,
                                          const torch::Tensor& starts, torch::Tensor* hidden_out) {
  const auto rows = features.size(0);
  if (!hidden.defined()) hidden = torch::zeros({rows, shape_.hidden}, features.options());
  const auto streams = hidden.size(0);
  assert(streams > 0 && rows % streams == 0);
  const auto steps = rows / streams;
  const auto x = actor_in_->forward(features).view({steps, streams, -1});
  torch::Tensor keep;
  if (starts.defined()) keep = (1.0 - starts.to(torch::kFloat32)).view({steps, streams, 1});
  std::vector<torch::Tensor> states;
  states.reserve(static_cast<std::size_t>(steps));
  auto h = hidden;
  for (int64_t t = 0; t < steps; ++t) {
    if (keep.defined()) h = h * keep[t];
    h = actor_gru_->forward(x[t], h);
    states.push_back(h);
  }
  *hidden_out = h;
  return actors_[0]->forward(torch::stack(states).view({rows, -1}));
}

torch::Tensor ActorCriticImpl::actor_logits(const torch::Tensor& features) {
  assert(!shape_.actor_gru && "the GRU actor needs its state: act(view, agent, hidden, starts)");
  const auto in = shape_.detach_actor_input ? features.detach() : features;
  if (actors_.size() == 1) return actors_[0]->forward(in);
  const auto heads = static_cast<int64_t>(actors_.size());
  assert(in.size(0) % heads == 0);
  const auto per_agent = in.view({in.size(0) / heads, heads, in.size(1)});
  std::vector<torch::Tensor> logits;
  for (int64_t i = 0; i < heads; ++i) logits.push_back(actors_[i]->forward(per_agent.select(1, i)));
  return torch::stack(logits, 1).view({in.size(0), -1});
}

torch::Tensor ActorCriticImpl::head_logits(int head, const torch::Tensor& features) {
  assert(head >= 0 && head < static_cast<int>(actors_.size()));
  assert(!shape_.actor_gru && "the GRU actor needs its state: act(view, agent, hidden, starts)");
  return actors_[head]->forward(shape_.detach_actor_input ? features.detach() : features);
}

std::vector<torch::Tensor> ActorCriticImpl::actor_parameters(int head) const {
  assert(head >= 0 && head < static_cast<int>(actors_.size()));
  auto params = actors_[head]->parameters();
  if (shape_.actor_gru) {
    for (const auto& p : actor_in_->parameters()) params.push_back(p);
    for (const auto& p : actor_gru_->parameters()) params.push_back(p);
  }
  return params;
}

// The same function as `encoder->forward(view)` (the modules and parameters are those of the
// Sequential, so checkpoints are unchanged), computed the way that is fast on a CPU
// (bench/train_bench; docs/training.md):
//  - the convolutions run on channels-last tensors, which oneDNN takes without reordering
//    (the first convolution's forward + backward about 2x faster at minibatch 1020);
//  - with valid convolutions, the first one skips the input rows and columns whose outputs the
//    max-pool would drop (9x9 view: an 8x8 input, 6x6 instead of 7x7 outputs, 27% less work);
//  - ReLU after the max-pool instead of before: max(relu(a), relu(b)) = relu(max(a, b)), so the
//    values are identical and the ReLU touches a quarter of the elements (gradients differ only
//    where two pooled inputs tie at a positive value);
//  - with valid convolutions and a 3x3 pooled map, the second convolution has a 1x1 output and
//    is the linear map of its flattened weights on the flattened map: one GEMM, no im2col.
torch::Tensor ActorCriticImpl::encode(const torch::Tensor& view) {
  auto& conv1 = *encoder->ptr<nn::Conv2dImpl>(0);
  auto& conv2 = *encoder->ptr<nn::Conv2dImpl>(3);
  auto& fc = *encoder->ptr<nn::LinearImpl>(6);
  auto x = view.contiguous(torch::MemoryFormat::ChannelsLast);
  // The max-pool (floor) drops the first convolution's last row and column when its output side
  // is odd (9x9 view: 7x7); the input rows and columns that feed only those are not convolved.
  if (used_input_ < x.size(2)) x = x.narrow(2, 0, used_input_).narrow(3, 0, used_input_);
  auto h = conv1.forward(x);
  h = torch::relu(torch::max_pool2d(h, 2));
  if (conv2_is_linear_) {
    h = torch::relu(torch::nn::functional::linear(
        h.flatten(1), conv2.weight.view({conv2.weight.size(0), -1}), conv2.bias));
  } else {
    h = torch::relu(conv2.forward(h)).flatten(1);
  }
  return torch::relu(fc.forward(h));
}

PolicyOutput ActorCriticImpl::act(const torch::Tensor& view, const torch::Tensor& agent,
                                  const torch::Tensor& hidden, const torch::Tensor& starts) {
  PolicyOutput out;
  const auto z = encode(view);
  torch::Tensor x;
  if (shape_.view_centre) {
    const auto r = shape_.view_size / 2;
    const auto centre = view.narrow(2, r - 1, 3).narrow(3, r - 1, 3).flatten(1);
    x = torch::cat({z, centre, agent}, 1);
  } else {
    x = torch::cat({z, agent}, 1);
  }
  const auto b = x.size(0);
  out.cause_logits = cause_head->forward(x).view({b, shape_.num_targets, shape_.num_causes + 1});
  out.cause_log_probs = log_softmax_last(out.cause_logits);
  auto probs = out.cause_log_probs.exp();
  if (!shape_.context_grad) probs = probs.detach();
  torch::Tensor context;
  if (shape_.use_tables) {
    out.fmea = fmea->forward(probs);
    out.risk = out.fmea.risk;
    context = torch::cat({out.fmea.mode_belief, out.fmea.effect_belief,
                          out.fmea.risk.unsqueeze(-1), out.fmea.confidence.unsqueeze(-1)},
                         -1);
  } else {
    out.risk = 1.0 - probs.select(-1, 0);
    context = torch::cat({probs, std::get<0>(probs.max(-1)).unsqueeze(-1)}, -1);
  }
  out.features = shape_.use_context ? torch::cat({x, context.view({b, -1})}, 1) : x;
  out.action_logits = shape_.actor_gru
                          ? gru_logits(out.features, hidden, starts, &out.hidden)
                          : actor_logits(out.features);
  return out;
}

torch::Tensor ActorCriticImpl::risk_above_cheapest_cause(const PolicyOutput& out) const {
  const auto hazard = 1.0 - out.cause_log_probs.select(-1, 0).exp();
  if (!shape_.use_tables) return out.risk - hazard;
  return out.risk - fmea->cause_risk().min() * hazard;
}

torch::Tensor ActorCriticImpl::value(const torch::Tensor& features, const torch::Tensor& alive,
                                     int num_agents, const torch::Tensor& state_grid,
                                     const torch::Tensor& state_features, bool cost) {
  const auto n = features.size(0);
  assert(n % num_agents == 0);
  const auto w = n / num_agents;
  const auto f = features.view({w, num_agents, -1});
  // What every agent of a world shares: the encoded global state, or the mean of the live
  // agents' features.
  torch::Tensor shared_in;
  if (shape_.centralized_critic) {
    assert(state_grid.defined() && state_grid.size(0) == w && state_features.size(0) == w);
    auto& encoder = cost ? cost_critic_state : critic_state;
    torch::Tensor grid = state_grid;
    if (shape_.patch_state_encoder) {
      const auto pad_w = patches(shape_.state_width) * kPatch - shape_.state_width;
      const auto pad_h = patches(shape_.state_height) * kPatch - shape_.state_height;
      if (pad_w > 0 || pad_h > 0) grid = torch::constant_pad_nd(grid, {0, pad_w, 0, pad_h});
    }
    // Channels-last: oneDNN's convolutions take it without reordering (as in encode()).
    shared_in = torch::cat(
        {encoder->forward(grid.contiguous(torch::MemoryFormat::ChannelsLast)), state_features},
        1);
  } else {
    const auto a = alive.view({w, num_agents, 1}).to(torch::kFloat32);
    shared_in = (f * a).sum(1) / a.sum(1).clamp_min(1.0);
  }
  auto& head = cost ? cost_critic : critic;
  assert(head && "cost critic requested but not built (NetworkShape::cost_critic)");
  // The first layer on [x_i, shared] is W_own x_i + W_shared shared + b: the shared half once per
  // world instead of once per agent, and no concatenated copy. Same parameters and function as
  // head->forward(cat(f, expanded shared)).
  auto& first = *head->ptr<nn::LinearImpl>(0);
  const auto width = f.size(2);
  const auto own = torch::nn::functional::linear(f.view({n, width}),
                                                 first.weight.narrow(1, 0, width), first.bias);
  const auto shared = torch::nn::functional::linear(
      shared_in, first.weight.narrow(1, width, shared_in.size(1)));
  auto h = (own.view({w, num_agents, -1}) + shared.unsqueeze(1)).view({n, -1});
  for (auto layer = head->begin() + 1; layer != head->end(); ++layer) h = layer->forward(h);
  return h.view({n});
}

}  // namespace fmea::policy
