#include "data_parallel.hpp"

#include <torch/torch.h>

#include <cstring>
#include <stdexcept>
#include <string>

namespace fmea::policy::internal {
namespace {

template <typename T>
void put(std::string* out, T v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <typename T>
T take(const std::string& in, std::size_t* pos) {
  if (*pos + sizeof(T) > in.size()) throw std::runtime_error("gather_events: truncated message");
  T v;
  std::memcpy(&v, in.data() + *pos, sizeof(T));
  *pos += sizeof(T);
  return v;
}

// Same machine word layout on every rank (one build of this code).
std::string serialize(const RolloutEvents& r) {
  std::string out;
  put<std::uint64_t>(&out, r.step_end.size());
  for (auto e : r.step_end) put<std::uint64_t>(&out, e);
  for (const auto& e : r.events) {
    for (int v : {e.episode, e.t, e.agent, e.cause, e.mode, e.effect}) put<std::int32_t>(&out, v);
    put<double>(&out, e.confidence);
    put<std::uint64_t>(&out, static_cast<std::uint64_t>(e.cause_belief.size()));
    for (Eigen::Index i = 0; i < e.cause_belief.size(); ++i) put<double>(&out, e.cause_belief[i]);
  }
  return out;
}

RolloutEvents deserialize(const std::string& in) {
  RolloutEvents r;
  std::size_t pos = 0;
  const auto steps = take<std::uint64_t>(in, &pos);
  for (std::uint64_t t = 0; t < steps; ++t) r.step_end.push_back(take<std::uint64_t>(in, &pos));
  const std::size_t count = r.step_end.empty() ? 0 : r.step_end.back();
  r.events.resize(count);
  for (auto& e : r.events) {
    e.episode = take<std::int32_t>(in, &pos);
    e.t = take<std::int32_t>(in, &pos);
    e.agent = take<std::int32_t>(in, &pos);
    e.cause = take<std::int32_t>(in, &pos);
    e.mode = take<std::int32_t>(in, &pos);
    e.effect = take<std::int32_t>(in, &pos);
    e.confidence = take<double>(in, &pos);
    e.cause_belief.resize(static_cast<Eigen::Index>(take<std::uint64_t>(in, &pos)));
    for (Eigen::Index i = 0; i < e.cause_belief.size(); ++i)
      e.cause_belief[i] = take<double>(in, &pos);
  }
  return r;
}

}  // namespace

std::vector<semantics::Event> gather_events(Communicator& comm, const RolloutEvents& mine) {
  std::vector<RolloutEvents> all;
  for (const auto& bytes : comm.allgather(serialize(mine))) all.push_back(deserialize(bytes));
  std::vector<semantics::Event> merged;
  for (std::size_t t = 0; t < mine.step_end.size(); ++t) {
    for (std::size_t r = 0; r < all.size(); ++r) {
      if (all[r].step_end.size() != mine.step_end.size()) {
        throw std::runtime_error("gather_events: rank " + std::to_string(r) + " recorded " +
                                 std::to_string(all[r].step_end.size()) + " steps, rank " +
                                 std::to_string(comm.rank()) + " " +
                                 std::to_string(mine.step_end.size()));
      }
      const std::size_t begin = t == 0 ? 0 : all[r].step_end[t - 1];
      merged.insert(merged.end(), all[r].events.begin() + static_cast<std::ptrdiff_t>(begin),
                    all[r].events.begin() + static_cast<std::ptrdiff_t>(all[r].step_end[t]));
    }
  }
  return merged;
}

torch::Tensor normalize_masked_global(Communicator& comm, const torch::Tensor& x,
                                      const torch::Tensor& mask) {
  std::vector<double> sums = {(x * mask).sum().item<double>(), mask.sum().item<double>()};
  comm.allreduce_sum(&sums);
  const double count = std::max(sums[1], 1.0);
  const double mean = sums[0] / count;
  std::vector<double> squares = {((x - mean).pow(2) * mask).sum().item<double>()};
  comm.allreduce_sum(&squares);
  const double std = std::sqrt(squares[0] / count);
  return (x - mean) / (std + 1e-8) * mask;
}

void update_normalizer_global(Communicator& comm, ValueNormalizer* normalizer, const float* x,
                              const float* mask, std::int64_t n) {
  std::vector<double> sums = {0.0, 0.0};
  for (std::int64_t i = 0; i < n; ++i) {
    if (mask[i] > 0.0f) {
      sums[0] += 1.0;
      sums[1] += x[i];
    }
  }
  comm.allreduce_sum(&sums);
  if (sums[0] == 0.0) return;
  const double mean = sums[1] / sums[0];
  std::vector<double> m2 = {0.0};
  for (std::int64_t i = 0; i < n; ++i) {
    if (mask[i] > 0.0f) m2[0] += (x[i] - mean) * (x[i] - mean);
  }
  comm.allreduce_sum(&m2);
  normalizer->merge(sums[0], mean, m2[0]);
}

void check_same_config(Communicator& comm, const nlohmann::json& config) {
  auto comparable = [](nlohmann::json j) {
    j.erase("out");
    j.erase("threads");
    return j;
  };
  const auto all = comm.allgather(comparable(config).dump());
  const auto lead = nlohmann::json::parse(all[0]);
  for (std::size_t r = 1; r < all.size(); ++r) {
    const auto other = nlohmann::json::parse(all[r]);
    for (const auto& [key, value] : lead.items()) {
      if (!other.contains(key) || other[key] != value) {
        throw std::invalid_argument("data parallel: rank " + std::to_string(r) +
                                    " has another config than rank 0: " + key + " is " +
                                    (other.contains(key) ? other[key].dump() : "absent") +
                                    " there, " + value.dump() + " on rank 0");
      }
    }
  }
}

}  // namespace fmea::policy::internal
