// The FMEA-Net actor-critic of section IV-B, in LibTorch.
//
//   view [B, C, V, V] --CNN--> z [B, 128]; x = [z, centre, agent features]  (shared encoder)
//                 Conv(32, 3x3, valid) ReLU, MaxPool 2x2, Conv(64, 3x3, valid) ReLU, FC(128) ReLU
//                 (views under 8x8 use padded convolutions so that something is left);
//                 centre: the view's 3x3 cells around the agent, every channel, as they are
//                 (`view_centre`): the pooled CNN blurs which neighbour is which, and the own
//                 cell and its four neighbours are what a move decision needs most
//   cause head:   x -> FC(64, ReLU) -> FC(T * (|C| + 1)) -> softmax per target
//                 (class 0 = "no hazard"; T = 5 action targets, or 1 = own cell only)
//   FMEA layer:   p_C = probs[1:]; mode = p_C W_CM; effect = mode W_ME; rho = <effect, s>;
//                 confidence = max class probability                    (tables are buffers,
//                                                                        never trained here)
//   context g:    per target [mode, effect, rho, confidence]            (T * (|M| + |E| + 2))
//   actor:        [x, g] -> 3 x FC(hidden, ReLU) -> logits over 5 actions
//                 (actor_gru: [x, g] -> FC(hidden, ReLU) -> GRU(hidden) -> 2 x FC(hidden, ReLU)
//                  -> logits; the GRU state runs over each agent's episode)
//   critics:      centralized (`centralized_critic`, MAPPO's CTDE critic): per agent
//                 [x_i, g_i, s, state features] -> 3 x FC(hidden, ReLU) -> value, with s the
//                 world's global state grid [K + 2, H, W] (vec_env.hpp) through
//                 2 x [Conv(32, 3x3, stride 2, pad 1) ReLU], FC(128) ReLU, once per world;
//                 pooled (the earlier form, kept for comparison): per agent
//                 [x_i, g_i, mean_j x_j, mean_j g_j] -> 3 x FC(hidden, ReLU) -> value (mean over
//                 the live agents of the same world).
//                 A second critic of the same shape estimates costs for the constrained methods.
//
// Where the paper is ambiguous: its text gives the cause head |C| outputs; we add the "no hazard"
// class so that a safe cell has a belief too, and the mode belief then sums to P(hazard). The
// encoder is shared by actor, critics and cause head and trained by all their losses; the context
// reaches the actor detached from the cause head unless `context_grad` is set, so the cause head
// learns causes (cross-entropy) and not whatever helps the policy.
#pragma once

#include "fmea/semantics/tables.hpp"

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/pooling.h>
#include <torch/nn/modules/rnn.h>

namespace fmea::policy {

struct NetworkShape {
  int view_channels = 0;
  int view_size = 9;
  int agent_features = 0;
  int num_causes = 6;
  int num_modes = 5;
  int num_effects = 4;
  int num_targets = 5;  // 5 action targets, or 1 (own cell)
  int num_actions = 5;
  int hidden = 128;
  bool use_context = true;
  bool use_tables = true;
  bool context_grad = false;
  bool cost_critic = false;
  // 1: one actor shared by all agents (MAPPO); N: one actor per agent (MACPO's heterogeneous
  // agents, updated one after another); rows b * N + i then use actor i.
  int actor_heads = 1;
  // Feed the actor a detached [x, g] (MACPO: the trust region acts on the actor heads alone; the
  // encoder learns from the critics and the cause head).
  bool detach_actor_input = false;
  // The recurrent actor (section IV-B's optional GRU, `hidden` units); one actor head only.
  bool actor_gru = false;
  // The 3x3 centre of the view appended to the CNN's output. Off here (the paper's network);
  // TrainConfig::view_centre turns it on by default.
  bool view_centre = false;
  // Critics on the global state (state_channels x state_height x state_width grid and
  // state_features) instead of the pooled local encodings. Off here; TrainConfig's
  // centralized_critic turns it on by default.
  bool centralized_critic = false;
  int state_channels = 0;
  int state_height = 0;
  int state_width = 0;
  int state_features = 0;
  // Output channels of the state encoder's first convolution (on the full grid, the critic's
  // dearest layer); TrainConfig::state_encoder_channels sets it.
  int state_encoder_channels = 32;
  // The state encoder's form: false two 3x3 stride-2 convolutions, true one 4x4 convolution with
  // stride 4 on non-overlapping patches (the grid padded with zeros on the right and bottom to a
  // multiple of 4), about a third of the arithmetic; TrainConfig::state_encoder picks it.
  bool patch_state_encoder = false;

  int context_size() const;
  // Width of x = [z, centre, agent features].
  int encoding_size() const;
};

// log_softmax / softmax over the last dimension. LibTorch 1.13's CPU kernel reduces a short last
// dimension (5 actions, 7 cause classes) about 5x slower than a leading one (measured on this
// machine), so a last dimension under 16 is reduced as dimension 0 of a transposed copy; the
// result has the input's shape (with transposed strides). Same values up to rounding.
torch::Tensor log_softmax_last(const torch::Tensor& x);
torch::Tensor softmax_last(const torch::Tensor& x);

struct FmeaOutput {
  torch::Tensor cause_probs;  // [B, T, |C| + 1]
  torch::Tensor mode_belief;  // [B, T, |M|]
  torch::Tensor effect_belief;// [B, T, |E|]
  torch::Tensor risk;         // [B, T]
  torch::Tensor confidence;   // [B, T]
};

// The differentiable cause -> mode -> effect propagation with the tables as non-trained buffers.
class FmeaLayerImpl : public torch::nn::Module {
 public:
  FmeaLayerImpl(int num_causes, int num_modes, int num_effects);
  // Copies tables into the buffers; with severity_weights false the severities become 1.
  void set_tables(const semantics::Tables& tables, bool severity_weights);
  // cause_probs [B, T, |C| + 1] -> beliefs, risk and confidence.
  FmeaOutput forward(const torch::Tensor& cause_probs) const;
  // [|C|]: the risk rho of a cell known to be of each cause (its expected severity w_c).
  torch::Tensor cause_risk() const;

  torch::Tensor w_cm, w_me, severity;
};
TORCH_MODULE(FmeaLayer);

struct PolicyOutput {
  torch::Tensor action_logits;  // [B, A]
  torch::Tensor cause_logits;   // [B, T, |C| + 1]
  torch::Tensor cause_log_probs;// [B, T, |C| + 1]: log_softmax of cause_logits (with gradient)
  FmeaOutput fmea;              // empty tensors when use_tables is false
  torch::Tensor risk;           // [B, T]: rho (tables) or P(hazard) (no tables)
  torch::Tensor features;       // [B, F]: [x, g] as the critics see it
  torch::Tensor hidden;         // GRU actor: [streams, hidden], the state after the last step
};

class ActorCriticImpl : public torch::nn::Module {
 public:
  explicit ActorCriticImpl(const NetworkShape& shape);

  // view [B, C, V, V], agent [B, F] -> actor outputs (B = worlds * agents).
  //
  // GRU actor: the rows are L steps of S streams, time-major (row t * S + s is step t of stream
  // s); `hidden` [S, H] is the state before step 0 (undefined: zeros, and L = 1), `starts`
  // [L * S] (1/0, optional) marks rows that begin an episode, where the state is set to zero
  // before the step; out.hidden is the state after step L - 1. The encoder, cause head, FMEA
  // layer and critic features are per row as for the feedforward actor, which ignores both.
  PolicyOutput act(const torch::Tensor& view, const torch::Tensor& agent,
                   const torch::Tensor& hidden = {}, const torch::Tensor& starts = {});
  // features [W * N, F] with alive [W * N] (1/0) -> value [W * N] (`cost` picks the cost critic).
  // The centralized critic also takes the W worlds' state: grid [W, K + 2, H, W'] and features
  // [W, 2 + 6 N] (vec_env.hpp); the pooled critic ignores them (they may be undefined).
  torch::Tensor value(const torch::Tensor& features, const torch::Tensor& alive, int num_agents,
                      const torch::Tensor& state_grid, const torch::Tensor& state_features,
                      bool cost = false);

  // Action logits of the actor(s) on features [W * N, F] (the rows of W worlds).
  torch::Tensor actor_logits(const torch::Tensor& features);
  // Logits of actor head `head` alone on features [B, F] (rows of that agent).
  torch::Tensor head_logits(int head, const torch::Tensor& features);
  // Parameters of actor head `head` (all actor parameters when there is one head).
  std::vector<torch::Tensor> actor_parameters(int head) const;

  // z [B, 128] of view [B, C, V, V]: the function of the `encoder` Sequential (its modules and
  // parameters), computed in a faster way (networks.cpp).
  torch::Tensor encode(const torch::Tensor& view);

  // [B, T]: out.risk minus what the cheapest cause would cost, rho - min_c w_c * P(hazard), so a
  // target of the cheapest cause costs 0 and one of cause c costs its excess w_c - min w
  // (TrainConfig::shaping_reference "cheapest-cause"). Without tables every cause's risk is 1
  // and the excess is 0.
  torch::Tensor risk_above_cheapest_cause(const PolicyOutput& out) const;

  FmeaLayer fmea{nullptr};
  const NetworkShape& shape() const { return shape_; }

 private:
  NetworkShape shape_;
  torch::nn::Sequential encoder{nullptr};
  torch::nn::Sequential cause_head{nullptr};
  std::vector<torch::nn::Sequential> actors_;  // feedforward: the heads; GRU: the part after it
  torch::nn::Sequential actor_in_{nullptr};    // GRU actor: FC(hidden, ReLU) before the GRU
  torch::nn::GRUCell actor_gru_{nullptr};
  torch::Tensor gru_logits(const torch::Tensor& features, torch::Tensor hidden,
                           const torch::Tensor& starts, torch::Tensor* hidden_out);
  torch::nn::Sequential critic{nullptr};
  torch::nn::Sequential cost_critic{nullptr};
  // Centralized critics: the state encoders (one per critic; the names begin with the critic's,
  // so they train with the critic's learning rate).
  torch::nn::Sequential critic_state{nullptr};
  torch::nn::Sequential cost_critic_state{nullptr};
  int encoder_out_ = 0;
  bool conv2_is_linear_ = false;  // valid convolutions with a 1x1 output (the 9x9 view)
  int used_input_ = 0;            // input side that reaches the pooled map
};
TORCH_MODULE(ActorCritic);

}  // namespace fmea::policy
