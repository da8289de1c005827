// The calibration report as text and as JSON.
#include "fmea/solvers/report.hpp"

#include "fmea/semantics/json_io.hpp"
#include "solvers_test_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <string>

namespace fmea::solvers {
namespace {

using semantics::Tables;

class Report : public ::testing::Test {
 protected:
  void SetUp() override {
    truth_ = testing::paper_true();
    prior_ = testing::paper_misspecified();
    const auto events = semantics::simulate_events(truth_, 20000, 1, semantics::DiagnosticModel{});
    report_ = Calibrator(options_).calibrate(prior_, events, &truth_);
  }
  Tables truth_, prior_;
  CalibrationOptions options_;
  CalibrationReport report_;
};

TEST_F(Report, TextSaysWhichLinksWereCorrectedFromWhatToWhat) {
  const std::string text = format_report(report_);
  EXPECT_NE(text.find("solver ceres: converged"), std::string::npos) << text;
  EXPECT_NE(text.find("corrected links (12):"), std::string::npos) << text;
  for (const EntryChange& e : report_.moved) {
    const std::string name = entry_name(report_.tables.schema, e);
    const auto line = text.find(name);
    ASSERT_NE(line, std::string::npos) << name;
    char prior[16], calibrated[16], reference[16];
    std::snprintf(prior, sizeof prior, "%.3f", e.prior);
    std::snprintf(calibrated, sizeof calibrated, "%.3f", e.calibrated);
    std::snprintf(reference, sizeof reference, "%.3f", e.reference);
    const std::string rest = text.substr(line, text.find('\n', line) - line);
    EXPECT_NE(rest.find(std::string(prior) + " -> " + calibrated), std::string::npos) << rest;
    EXPECT_NE(rest.find(std::string("(reference ") + reference + ")"), std::string::npos) << rest;
  }
  EXPECT_NE(text.find("P(slip | slippery_terrain)  "), std::string::npos);
  EXPECT_NE(text.find("every other link moved at most"), std::string::npos);
  EXPECT_NE(text.find("distance to the reference"), std::string::npos);

  const CalibrationReport quiet = Calibrator().calibrate(prior_, {});
  EXPECT_NE(format_report(quiet).find("no link moved more than the report threshold"),
            std::string::npos);
}

TEST_F(Report, JsonHasEverythingWithIds) {
  const nlohmann::json j = report_to_json(report_, options_);
  EXPECT_EQ(j.at("format"), "fmeanet-calibration-report");
  EXPECT_EQ(j.at("version"), 1);
  EXPECT_EQ(j.at("solver").at("backend"), "ceres");
  EXPECT_EQ(j.at("solver").at("converged"), true);
  EXPECT_EQ(j.at("options").at("prior_strength"), 20.0);
  EXPECT_TRUE(j.at("options").at("lambda_kl").is_null());
  EXPECT_EQ(j.at("options").at("tau_conf"), 0.5);
  EXPECT_EQ(j.at("events").at("given"), 20000u);
  EXPECT_EQ(j.at("events").at("in_data").get<std::size_t>() +
                j.at("events").at("gated_out").get<std::size_t>(),
            20000u);
  EXPECT_DOUBLE_EQ(j.at("objective").at("total").get<double>(), report_.objective.total);
  ASSERT_EQ(j.at("moved").size(), report_.moved.size());
  const auto& first = j.at("moved").at(0);
  EXPECT_EQ(first.at("table"), "w_cm");
  EXPECT_EQ(first.at("from"), "slippery_terrain");
  EXPECT_EQ(first.at("to"), "slip");
  EXPECT_DOUBLE_EQ(first.at("prior").get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(first.at("reference").get<double>(), 0.7);
  EXPECT_DOUBLE_EQ(first.at("change").get<double>(),
                   first.at("calibrated").get<double>() - first.at("prior").get<double>());
  EXPECT_EQ(j.at("tables").at("w_cm").size(), 6u);
  EXPECT_EQ(j.at("tables").at("w_cm").at(0).size(), 5u);
  EXPECT_EQ(j.at("tables").at("modes").at(4), "comm_drop");
  EXPECT_TRUE(j.at("kl_to_prior").at("w_me").contains("comm_drop"));
  EXPECT_LT(j.at("reference").at("calibrated").at("max_abs").get<double>(),
            j.at("reference").at("prior").at("max_abs").get<double>());
  EXPECT_FALSE(report_to_json(Calibrator().calibrate(prior_, {}), options_).contains("reference"));
}

TEST_F(Report, SaveReportWritesTheJsonAtomically) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "fmeanet_report_test.json").string();
  save_report(path, report_, options_);
  const nlohmann::json j = nlohmann::json::parse(semantics::read_file(path));
  EXPECT_EQ(j, report_to_json(report_, options_));
  std::remove(path.c_str());
  EXPECT_THROW(save_report("/proc/no/such/dir/report.json", report_, options_), std::runtime_error);
}

}  // namespace
}  // namespace fmea::solvers
