// `make demo`'s job at a tiny budget: every section of the report, the headroom and the
// crossings written as JSON and consistent with each other, the figures drawn.
#include "fmea/experiments/demo.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace fmea::experiments {
namespace {

namespace fs = std::filesystem;

nlohmann::json read_json(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

bool is_png(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[8] = {};
  in.read(magic, 8);
  return in && std::string(magic + 1, 3) == "PNG";
}

TEST(DemoTiny, ReportsHeadroomCrossingsAndTableError) {
  DemoOptions o;
  o.out = ::testing::TempDir() + "/fmeanet-demo-" + std::to_string(::getpid());
  fs::remove_all(o.out);
  o.agent_steps = 3072;  // one iteration of the quick preset's 8 worlds x 128 steps x 3 agents
  o.t_max = 40;
  o.eval_maps = 2;
  o.threads = 1;
  const std::string report = run_demo(o);

  for (const char* text :
       {"## 1. FMEA semantics", "## 2. Offline calibration", "## 3. The world and its semantic "
        "headroom", "layout rooms", "headroom = (J_prior - J_truth) / J_prior", "## 4. Training",
        "largest table entry error to the truth, fmea-net", "## 5. Evaluation, PM suite",
        "oracle-risk, planning with the truth", "| fmea-net |", "| static-fmea |",
        "Hazard entries per episode by cause", "## 6. Figures", "planners' frontier",
        "coverage gap at equal risk (points)"}) {
    EXPECT_NE(report.find(text), std::string::npos) << text;
  }

  // The planners' entries in crossings.json are the headroom's (the same episodes, counted by
  // the same counter); every policy has a count for every cause.
  const auto headroom = read_json(o.out + "/headroom.json");
  const auto crossings = read_json(o.out + "/crossings.json");
  EXPECT_EQ(crossings["episodes"], 2);
  EXPECT_EQ(headroom["episodes"], 2);
  const auto& entries = crossings["entries_per_episode"];
  EXPECT_EQ(entries["oracle-risk-truth"], headroom["with_truth"]["entries_per_episode"]);
  EXPECT_EQ(entries["oracle-risk-prior"], headroom["with_prior"]["entries_per_episode"]);
  for (const char* policy : {"oracle-risk-truth", "oracle-risk-prior", "static-fmea", "fmea-net"}) {
    ASSERT_TRUE(entries.contains(policy)) << policy;
    EXPECT_EQ(entries[policy].size(), 6u) << policy;
    for (const auto& [cause, n] : entries[policy].items()) EXPECT_GE(n.get<double>(), 0.0);
    EXPECT_TRUE(is_png(o.out + "/crossings_" + policy + ".png")) << policy;
  }
  // The frontier of the same episodes, both sweeps; its never-declining end is the headroom's
  // truth plan (the same planner on the same episodes).
  const auto frontier = read_json(o.out + "/frontier.json");
  EXPECT_EQ(frontier["episodes"], 2);
  ASSERT_FALSE(frontier["with_truth"]["envelope"].empty());
  ASSERT_TRUE(frontier["with_prior"].is_object());
  const auto& never = frontier["with_truth"]["points"].back();
  EXPECT_TRUE(never["cell_worth"].is_null());
  EXPECT_DOUBLE_EQ(never["j_risk"]["mean"].get<double>(),
                   headroom["with_truth"]["j_risk"]["mean"].get<double>());
  for (const char* figure : {"fig2_training.png", "table_error_training.png", "fig1_medium.png",
                             "frontier.png"}) {
    EXPECT_TRUE(is_png(o.out + "/" + figure)) << figure;
  }
  EXPECT_TRUE(fs::exists(o.out + "/report.md"));
  EXPECT_TRUE(fs::exists(o.out + "/eval-fmea-net.json"));
  if (!HasFailure()) fs::remove_all(o.out);
}

}  // namespace
}  // namespace fmea::experiments
