#include "fmea/policy/flat_adam.hpp"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace fmea::policy {
namespace {

// Two groups of parameters of assorted shapes, and a copy of them.
struct Params {
  std::vector<torch::Tensor> a, b;
  std::vector<torch::Tensor> all() const {
    auto v = a;
    v.insert(v.end(), b.begin(), b.end());
    return v;
  }
};

Params make_params(std::uint64_t seed) {
  torch::manual_seed(seed);
  Params p;
  for (auto sizes : std::vector<std::vector<int64_t>>{{4, 3}, {3}, {2, 2, 5}}) {
    p.a.push_back(torch::randn(sizes, torch::requires_grad()));
  }
  for (auto sizes : std::vector<std::vector<int64_t>>{{6, 2}, {1}}) {
    p.b.push_back(torch::randn(sizes, torch::requires_grad()));
  }
  return p;
}

Params clone(const Params& p) {
  Params c;
  for (const auto& t : p.a) c.a.push_back(t.detach().clone().requires_grad_());
  for (const auto& t : p.b) c.b.push_back(t.detach().clone().requires_grad_());
  return c;
}

// Gradients of the same deterministic loss for step k.
void set_gradients(const Params& p, int k) {
  torch::manual_seed(100 + k);
  for (auto& t : p.all()) t.mutable_grad() = torch::randn_like(t) * (k % 2 == 0 ? 10.0 : 0.01);
}

double max_difference(const Params& x, const Params& y) {
  double d = 0.0;
  const auto xs = x.all(), ys = y.all();
  for (std::size_t i = 0; i < xs.size(); ++i) {
    d = std::max(d, (xs[i] - ys[i]).abs().max().item<double>());
  }
  return d;
}

std::unique_ptr<torch::optim::Adam> per_parameter_adam(const Params& p) {
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(p.a, std::make_unique<torch::optim::AdamOptions>(3e-2));
  groups.emplace_back(p.b, std::make_unique<torch::optim::AdamOptions>(1e-1));
  return std::make_unique<torch::optim::Adam>(std::move(groups));
}

void reference_step(torch::optim::Adam& adam, const Params& p, double max_norm) {
  torch::nn::utils::clip_grad_norm_(p.all(), max_norm);
  adam.step();
}

void flat_step(FlatAdam& adam, double max_norm) {
  adam.gather_gradients();
  adam.clip_gathered_norm(max_norm);
  adam.step();
}

// Steps with large gradients (clipped) and small ones (not clipped) alternate.
TEST(FlatAdam, StepsLikePerParameterAdamWithGradientClipping) {
  const Params ref = make_params(1);
  const Params flat = clone(ref);
  auto adam = per_parameter_adam(ref);
  FlatAdam flat_adam({{flat.a, 3e-2}, {flat.b, 1e-1}});
  EXPECT_EQ(flat_adam.size(0), 12 + 3 + 20);
  EXPECT_EQ(flat_adam.size(1), 12 + 1);
  ASSERT_GT(max_difference(ref, make_params(2)), 0.1);  // the comparison can fail
  for (int k = 0; k < 6; ++k) {
    set_gradients(ref, k);
    set_gradients(flat, k);
    reference_step(*adam, ref, 1.0);
    flat_step(flat_adam, 1.0);
    EXPECT_LT(max_difference(ref, flat), 1e-6) << "step " << k;
  }
  // The parameters moved (each step by about the learning rate).
  EXPECT_GT(max_difference(flat, make_params(1)), 0.05);
}

TEST(FlatAdam, ClipReturnsTheNormAndScalesOnlyAboveTheBound) {
  const Params p = make_params(3);
  FlatAdam adam({{p.a, 1e-3}, {p.b, 1e-3}});
  for (auto& t : p.all()) t.mutable_grad() = torch::full_like(t, 0.5);
  const auto& grads = adam.gather_gradients();
  const double n = static_cast<double>(grads[0].numel() + grads[1].numel());
  EXPECT_NEAR(adam.clip_gathered_norm(1e9), 0.5 * std::sqrt(n), 1e-5);
  EXPECT_NEAR(grads[0][0].item<double>(), 0.5, 1e-7);  // not clipped
  EXPECT_NEAR(adam.clip_gathered_norm(1.0), 0.5 * std::sqrt(n), 1e-5);
  const double joint = std::sqrt(grads[0].pow(2).sum().item<double>() +
                                 grads[1].pow(2).sum().item<double>());
  EXPECT_NEAR(joint, 1.0, 1e-5);
}

// Parameters are read at every step: a change made between steps (a load, a broadcast) is kept.
TEST(FlatAdam, SeesParametersChangedBetweenSteps) {
  const Params p = make_params(4);
  FlatAdam adam({{p.a, 1e-2}, {p.b, 1e-2}});
  {
    torch::NoGradGuard no_grad;
    p.a[0].fill_(7.0);
  }
  for (auto& t : p.all()) t.mutable_grad() = torch::zeros_like(t);
  flat_step(adam, 1.0);
  // Zero gradient, zero moments: Adam leaves the values where they were.
  EXPECT_TRUE(torch::allclose(p.a[0], torch::full_like(p.a[0], 7.0)));
}

TEST(FlatAdam, ZeroGradClearsAndMissingGradientsCountAsZero) {
  const Params p = make_params(5);
  FlatAdam adam({{p.a, 1e-2}, {p.b, 1e-2}});
  for (auto& t : p.all()) t.mutable_grad() = torch::ones_like(t);
  adam.zero_grad();
  for (const auto& t : p.all()) EXPECT_FALSE(t.grad().defined());
  p.a[1].mutable_grad() = torch::ones_like(p.a[1]);
  const auto& grads = adam.gather_gradients();
  EXPECT_DOUBLE_EQ(grads[0].sum().item<double>(), 3.0);
  EXPECT_DOUBLE_EQ(grads[1].sum().item<double>(), 0.0);
}

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "flat_adam_" + name;
}

// save/load continues with the same moments; a per-parameter Adam file (checkpoints written
// before FlatAdam) is converted, and the steps after it equal those of the per-parameter Adam.
TEST(FlatAdam, SaveLoadAndConversionOfPerParameterAdamFiles) {
  const Params ref = make_params(6);
  auto adam = per_parameter_adam(ref);
  for (int k = 0; k < 3; ++k) {
    set_gradients(ref, k);
    reference_step(*adam, ref, 1.0);
  }
  const auto legacy_file = temp_path("legacy.pt");
  torch::save(*adam, legacy_file);

  const Params flat = clone(ref);
  FlatAdam converted({{flat.a, 3e-2}, {flat.b, 1e-1}});
  converted.load(legacy_file);
  const auto flat_file = temp_path("flat.pt");
  converted.save(flat_file);
  const Params again = clone(ref);
  FlatAdam reloaded({{again.a, 3e-2}, {again.b, 1e-1}});
  reloaded.load(flat_file);

  for (int k = 3; k < 6; ++k) {
    for (const Params* p : {&ref, &flat, &again}) set_gradients(*p, k);
    reference_step(*adam, ref, 1.0);
    flat_step(converted, 1.0);
    flat_step(reloaded, 1.0);
    EXPECT_LT(max_difference(ref, flat), 1e-6) << "step " << k;
    EXPECT_LT(max_difference(ref, again), 1e-6) << "step " << k;
  }
  // Without the moments the steps would differ: a fresh FlatAdam does not match.
  const Params fresh_p = clone(ref);
  FlatAdam fresh({{fresh_p.a, 3e-2}, {fresh_p.b, 1e-1}});
  const Params ref2 = clone(ref);
  set_gradients(ref2, 9);
  set_gradients(fresh_p, 9);
  set_gradients(ref, 9);
  reference_step(*adam, ref, 1.0);
  flat_step(fresh, 1.0);
  EXPECT_GT(max_difference(ref, fresh_p), 1e-4);
  std::remove(legacy_file.c_str());
  std::remove(flat_file.c_str());
}

TEST(FlatAdam, LoadOfAnotherFileNamesIt) {
  const Params p = make_params(7);
  FlatAdam adam({{p.a, 1e-2}, {p.b, 1e-2}});
  const auto bad = temp_path("bad.pt");
  std::ofstream(bad) << "not an optimizer";
  try {
    adam.load(bad);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad), std::string::npos) << e.what();
  }
  // A file of an optimizer over other parameters (other group sizes) is refused as well.
  const Params other = make_params(8);
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(std::vector<torch::Tensor>{other.a[0]},
                      std::make_unique<torch::optim::AdamOptions>(1e-2));
  torch::optim::Adam small(std::move(groups));
  other.a[0].mutable_grad() = torch::ones_like(other.a[0]);
  small.step();
  const auto wrong = temp_path("wrong.pt");
  torch::save(small, wrong);
  EXPECT_THROW(adam.load(wrong), std::runtime_error);
  std::remove(bad.c_str());
  std::remove(wrong.c_str());
}

// torch::load opens what it is given: a FIFO would block it until a writer came. Refused first,
// naming the file and what it is.
TEST(FlatAdam, LoadRefusesWhatIsNotARegularFileWithoutBlocking) {
  const Params p = make_params(7);
  FlatAdam adam({{p.a, 1e-2}, {p.b, 1e-2}});
  const auto fifo = temp_path("fifo.pt");
  std::remove(fifo.c_str());
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    adam.load(fifo);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(fifo + ": is a FIFO, expected a regular file"),
              std::string::npos)
        << e.what();
  }
  std::remove(fifo.c_str());
  try {
    adam.load("/dev/zero");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/zero: is a character device"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace fmea::policy
