#include "fmea/policy/flat_adam.hpp"

#include "fmea/policy/trust_region.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <torch/serialize.h>
#include <torch/torch.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace fmea::policy {
namespace {

std::vector<torch::Tensor> flat_views(const std::vector<torch::Tensor>& tensors) {
  std::vector<torch::Tensor> views;
  views.reserve(tensors.size());
  for (const auto& t : tensors) views.push_back(t.view({-1}));
  return views;
}

std::string state_key(const torch::Tensor& t) {
  return c10::guts::to_string(t.unsafeGetTensorImpl());
}

}  // namespace

FlatAdam::FlatAdam(std::vector<Group> groups) : groups_(std::move(groups)) {
  torch::NoGradGuard no_grad;
  std::vector<torch::optim::OptimizerParamGroup> adam_groups;
  for (const auto& g : groups_) {
    std::int64_t n = 0;
    for (const auto& p : g.params) {
      if (!p.is_contiguous() || p.scalar_type() != torch::kFloat32) {
        throw std::invalid_argument("FlatAdam: parameters must be contiguous float32 tensors");
      }
      n += p.numel();
    }
    auto flat = torch::empty({n}, torch::kFloat32);
    if (n > 0) torch::cat_out(flat, flat_views(g.params));
    flat.mutable_grad() = torch::zeros({n}, torch::kFloat32);
    flat_.push_back(flat);
    flat_grad_.push_back(flat.grad());
    adam_groups.emplace_back(std::vector<torch::Tensor>{flat},
                             std::make_unique<torch::optim::AdamOptions>(g.lr));
  }
  adam_ = std::make_unique<torch::optim::Adam>(std::move(adam_groups));
}

void FlatAdam::zero_grad() {
  for (auto& g : groups_) {
    for (auto& p : g.params) p.mutable_grad() = torch::Tensor();
  }
}

const std::vector<torch::Tensor>& FlatAdam::gather_gradients() {
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    const auto& params = groups_[i].params;
    if (params.empty()) continue;
    std::vector<torch::Tensor> grads;
    grads.reserve(params.size());
    for (const auto& p : params) {
      grads.push_back(p.grad().defined() ? p.grad().reshape({-1}) : torch::zeros({p.numel()}));
    }
    torch::cat_out(flat_grad_[i], grads);
  }
  return flat_grad_;
}

double FlatAdam::clip_gathered_norm(double max_norm) {
  torch::NoGradGuard no_grad;
  double sum_sq = 0.0;
  for (const auto& g : flat_grad_) {
    if (g.numel() > 0) sum_sq += g.pow(2).sum().item<double>();
  }
  const double norm = std::sqrt(sum_sq);
  // The coefficient of clip_grad_norm_: max_norm / (norm + 1e-6), applied when below 1.
  const double coef = max_norm / (norm + 1e-6);
  if (coef < 1.0) {
    for (auto& g : flat_grad_) g.mul_(coef);
  }
  return norm;
}

void FlatAdam::step() {
  torch::NoGradGuard no_grad;
  // The parameters are the source of truth: take their current values, step, write back.
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    if (!groups_[i].params.empty()) torch::cat_out(flat_[i], flat_views(groups_[i].params));
  }
  adam_->step();
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    if (!groups_[i].params.empty()) assign_flat_parameters(groups_[i].params, flat_[i]);
  }
}

// Serialized in memory and written by write_file_atomic, so that a failed write says why (errno).
void FlatAdam::save(const std::string& path) const {
  std::ostringstream bytes;
  torch::save(*adam_, bytes);
  semantics::write_file_atomic(path, std::move(bytes).str());
}

void FlatAdam::load(const std::string& path) {
  semantics::require_regular_file(path);  // torch::load would block on a FIFO
  load_bytes(semantics::read_input_file(path), path);
}

void FlatAdam::load_bytes(const std::string& bytes, const std::string& where) {
  std::string flat_error;
  try {
    std::istringstream in(bytes);
    torch::load(*adam_, in);
    return;
  } catch (const c10::Error& e) {
    flat_error = e.what_without_backtrace();
  }
  // A checkpoint from before FlatAdam: torch::optim::Adam over the same parameters one by one.
  std::vector<torch::optim::OptimizerParamGroup> legacy_groups;
  for (const auto& g : groups_) {
    legacy_groups.emplace_back(g.params, std::make_unique<torch::optim::AdamOptions>(g.lr));
  }
  torch::optim::Adam legacy(std::move(legacy_groups));
  try {
    std::istringstream in(bytes);
    torch::load(legacy, in);
  } catch (const c10::Error& e) {
    throw std::runtime_error(where + ": not an optimizer state of this network (" + flat_error +
                             "; read as a per-parameter Adam: " + e.what_without_backtrace() +
                             ")");
  }
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < groups_.size(); ++i) {
    const auto& params = groups_[i].params;
    if (params.empty()) continue;
    std::vector<torch::Tensor> avg, avg_sq;
    std::int64_t step = -1;
    bool any = false;
    for (const auto& p : params) {
      const auto it = legacy.state().find(state_key(p));
      if (it == legacy.state().end()) {
        // Never stepped: zero moments, like a fresh Adam.
        avg.push_back(torch::zeros({p.numel()}));
        avg_sq.push_back(torch::zeros({p.numel()}));
        continue;
      }
      const auto& s = static_cast<const torch::optim::AdamParamState&>(*it->second);
      if (step >= 0 && s.step() != step) {
        throw std::runtime_error(where + ": per-parameter Adam state with different step counts "
                                 "in one group; cannot convert");
      }
      step = s.step();
      any = true;
      avg.push_back(s.exp_avg().reshape({-1}));
      avg_sq.push_back(s.exp_avg_sq().reshape({-1}));
    }
    if (!any) continue;
    auto state = std::make_unique<torch::optim::AdamParamState>();
    state->step(step);
    state->exp_avg(torch::cat(avg));
    state->exp_avg_sq(torch::cat(avg_sq));
    adam_->state()[state_key(flat_[i])] = std::move(state);
  }
}

}  // namespace fmea::policy
