// The TorchScript actor (fmea/policy/export.hpp) against ActorCritic::act: every network form the
// trainer builds (tables or not, context or not, the view's centre, padded small views, several
// actor heads, the GRU actor over several steps), saved to a file and loaded with
// torch::jit::load as a PyTorch user would, gives the same logits, cause beliefs and risk.
#include "fmea/policy/export.hpp"

#include "fmea/semantics/inference.hpp"
#include "fmea/semantics/presets.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/script.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>

namespace fmea::policy {
namespace {

struct Form {
  const char* name;
  NetworkShape shape;
};

std::vector<Form> forms() {
  NetworkShape base;
  base.view_channels = 9;
  base.view_size = 9;
  base.agent_features = 12;
  base.view_centre = true;
  std::vector<Form> f{{"paper, centre", base}};
  NetworkShape s = base;
  s.view_centre = false;
  f.push_back({"paper", s});
  s = base;
  s.use_tables = false;
  f.push_back({"no tables", s});
  s = base;
  s.use_context = false;
  f.push_back({"no context", s});
  s = base;
  s.num_targets = 1;
  f.push_back({"own cell only", s});
  s = base;
  s.view_size = 5;
  f.push_back({"5x5 view, padded", s});
  s = base;
  s.actor_heads = 3;
  f.push_back({"3 actor heads", s});
  s = base;
  s.hidden = 32;
  s.actor_gru = true;
  f.push_back({"GRU actor", s});
  return f;
}

// A network with its initial parameters scaled up (the actor's last layer starts near zero) and
// the paper's misspecified tables.
ActorCritic network(const NetworkShape& shape) {
  torch::manual_seed(7);
  ActorCritic net(shape);
  torch::NoGradGuard no_grad;
  for (auto& p : net->parameters()) p.add_(torch::randn_like(p) * 0.1);
  net->fmea->set_tables(
      semantics::tables_from_graph(semantics::load_preset("paper-misspecified")), true);
  net->eval();
  return net;
}

TEST(ExportTorchscript, TheLoadedModuleComputesWhatActComputes) {
  const auto path = std::filesystem::temp_directory_path() / "fmea_export_test_actor.pt";
  for (const Form& form : forms()) {
    SCOPED_TRACE(form.name);
    ActorCritic net = network(form.shape);
    const NetworkShape& s = form.shape;
    export_torchscript(net, path.string());
    torch::jit::Module loaded = torch::jit::load(path.string());
    const int64_t rows = 6;  // two worlds of three agents (the 3-head form needs N | rows)
    torch::manual_seed(11);
    torch::Tensor hidden = s.actor_gru ? torch::zeros({rows, s.hidden}) : torch::Tensor();
    torch::Tensor script_hidden = hidden;
    for (int step = 0; step < (s.actor_gru ? 4 : 1); ++step) {
      // Observations as the world gives them: mostly 0/1 channels, a few teammate counts.
      const auto view = (torch::rand({rows, s.view_channels, s.view_size, s.view_size}) < 0.3)
                            .to(torch::kFloat32);
      const auto features = torch::rand({rows, s.agent_features}) * 2 - 1;
      torch::NoGradGuard no_grad;
      const PolicyOutput out = net->act(view, features, hidden);
      std::vector<torch::jit::IValue> inputs{view, features};
      if (s.actor_gru) inputs.push_back(script_hidden);
      const auto result = loaded.forward(inputs).toTuple()->elements();
      ASSERT_EQ(result.size(), s.actor_gru ? 4u : 3u);
      const auto logits = result[0].toTensor(), probs = result[1].toTensor(),
                 risk = result[2].toTensor();
      EXPECT_EQ(logits.sizes(), out.action_logits.sizes());
      EXPECT_TRUE(torch::allclose(logits, out.action_logits, 1e-4, 1e-5))
          << (logits - out.action_logits).abs().max().item<float>();
      EXPECT_TRUE(torch::allclose(probs, out.cause_log_probs.exp(), 1e-4, 1e-6));
      EXPECT_TRUE(torch::allclose(risk, out.risk, 1e-4, 1e-6));
      // The logits differ between rows: the test compares a function, not a constant.
      EXPECT_GT((logits - logits[0]).abs().max().item<float>(), 1e-3);
      if (s.actor_gru) {
        script_hidden = result[3].toTensor();
        EXPECT_TRUE(torch::allclose(script_hidden, out.hidden, 1e-4, 1e-6));
        hidden = out.hidden;
      }
    }
  }
  std::filesystem::remove(path);
}

TEST(ExportTorchscript, HoldsCopiesAndNoCritic) {
  ActorCritic net = network(forms()[0].shape);
  torch::jit::Module m = actor_script(net);
  std::vector<std::string> names;
  for (const auto& p : m.named_parameters()) names.push_back(p.name);
  EXPECT_THAT(names, ::testing::Contains("encoder_0_weight"));
  EXPECT_THAT(names, ::testing::Contains("actor_6_bias"));
  for (const auto& n : names) EXPECT_EQ(n.find("critic"), std::string::npos) << n;
  // Changing the network afterwards leaves the module as it was.
  const auto view = torch::zeros({3, 9, 9, 9});
  const auto features = torch::zeros({3, 12});
  const auto before = m.forward({view, features}).toTuple()->elements()[0].toTensor().clone();
  {
    torch::NoGradGuard no_grad;
    for (auto& p : net->parameters()) p.add_(1.0);
  }
  EXPECT_TRUE(torch::equal(m.forward({view, features}).toTuple()->elements()[0].toTensor(),
                           before));
  EXPECT_THAT(actor_script_source(net), ::testing::HasSubstr("torch.conv2d(view"));
  // A path under a file cannot be written; the error names it.
  const auto file = std::filesystem::temp_directory_path() / "fmea_export_test_file";
  { std::ofstream(file) << "x"; }
  const std::string under = (file / "actor.pt").string();
  EXPECT_THAT([&] { export_torchscript(net, under); },
              ::testing::ThrowsMessage<std::runtime_error>(::testing::HasSubstr(under)));
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace fmea::policy
