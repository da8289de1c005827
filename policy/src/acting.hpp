// Internal: the pieces of acting in the world shared by training rollouts and evaluation.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <random>
#include <vector>

namespace fmea::policy::internal {

inline torch::Tensor wrap(const float* data, std::vector<int64_t> sizes) {
  return torch::from_blob(const_cast<float*>(data), sizes, torch::kFloat32);
}

inline torch::Tensor wrap(const std::int64_t* data, std::vector<int64_t> sizes) {
  return torch::from_blob(const_cast<std::int64_t*>(data), sizes, torch::kInt64);
}

// Draws one action per row of `log_probs` ([K, A], contiguous float) by inverse CDF with `rng`,
// or takes the argmax when greedy; writes actions[0..K).
inline void choose_actions(const torch::Tensor& log_probs, std::mt19937_64& rng, bool greedy,
                           int* actions) {
  const auto k_rows = log_probs.size(0);
  const auto a_cols = log_probs.size(1);
  const float* lp = log_probs.data_ptr<float>();
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  for (int64_t k = 0; k < k_rows; ++k) {
    const float* row = lp + k * a_cols;
    int chosen = static_cast<int>(a_cols) - 1;
    if (greedy) {
      for (int64_t j = 0; j < a_cols; ++j) {
        if (row[j] > row[chosen]) chosen = static_cast<int>(j);
      }
    } else {
      const float u = uniform(rng);
      float acc = 0.0f;
      for (int64_t j = 0; j < a_cols; ++j) {
        acc += std::exp(row[j]);
        if (u < acc) {
          chosen = static_cast<int>(j);
          break;
        }
      }
    }
    actions[k] = chosen;
  }
}

}  // namespace fmea::policy::internal
