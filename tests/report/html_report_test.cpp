#include "fmea/report/html_report.hpp"

#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/tables.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

namespace fmea::report {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(HtmlEscape, EscapesMarkupCharacters) {
  EXPECT_EQ(html_escape("<a href=\"x\">Tom & Jerry's</a>"),
            "&lt;a href=&quot;x&quot;&gt;Tom &amp; Jerry&#39;s&lt;/a&gt;");
}

TEST(HtmlReport, MovedEntriesAreThoseWhosePriorLiesOutsideTheirInterval) {
  semantics::FmeaGraph prior = semantics::load_preset("paper-misspecified");
  const semantics::Tables truth = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  const semantics::Tables p = semantics::tables_from_graph(prior);
  ReportInputs in;
  in.prior = &prior;
  in.calibrated = truth;
  solvers::EntryIntervals iv;
  // +-0.01 around the truth: an entry is moved exactly when the prior is off by more.
  iv.cm_lower = (truth.w_cm.array() - 0.01).max(0.0);
  iv.cm_upper = (truth.w_cm.array() + 0.01).min(1.0);
  iv.me_lower = (truth.w_me.array() - 0.01).max(0.0);
  iv.me_upper = (truth.w_me.array() + 0.01).min(1.0);
  std::size_t wrong = 0;
  for (int r = 0; r < p.num_causes(); ++r) {
    for (int c = 0; c < p.num_modes(); ++c) {
      if (!p.cm_support(r, c)) {
        iv.cm_lower(r, c) = iv.cm_upper(r, c) = NAN;
      } else {
        wrong += std::abs(p.w_cm(r, c) - truth.w_cm(r, c)) > 0.01;
      }
    }
  }
  for (int r = 0; r < p.num_modes(); ++r) {
    for (int c = 0; c < p.num_effects(); ++c) {
      if (!p.me_support(r, c)) {
        iv.me_lower(r, c) = iv.me_upper(r, c) = NAN;
      } else {
        wrong += std::abs(p.w_me(r, c) - truth.w_me(r, c)) > 0.01;
      }
    }
  }
  in.intervals = iv;
  in.graph_svg = "<svg id=\"g\"></svg>";
  in.title = "Rover <test>";
  const std::string html = html_report(in);
  EXPECT_EQ(wrong, 12u);  // the paper's mis-specified prior
  EXPECT_THAT(html, HasSubstr("Entries that moved (12)"));
  // Each moved entry has one row in the moved list and one in its table.
  EXPECT_EQ(count(html, "<tr class=\"moved\">"), 2 * wrong);
  EXPECT_THAT(html, HasSubstr("<title>Rover &lt;test&gt;</title>"));
  EXPECT_THAT(html, HasSubstr("<svg id=\"g\"></svg>"));
  EXPECT_THAT(html, HasSubstr("id=\"ranking-before\""));
  EXPECT_THAT(html, HasSubstr("No event log given"));
  EXPECT_THAT(html, Not(HasSubstr("http")));
}

TEST(HtmlReport, WithoutIntervalsTheThresholdDecidesAndTheReasonIsShown) {
  const semantics::FmeaGraph prior = semantics::load_preset("paper-misspecified");
  ReportInputs in;
  in.prior = &prior;
  in.calibrated = semantics::tables_from_graph(semantics::load_preset("paper-true"));
  in.intervals_note = "no event log given (--events)";
  in.graph_note = "dot not run";
  semantics::Event event;
  event.cause = 0;
  event.mode = 0;
  const std::vector<semantics::Event> log(3, event);
  in.events = &log;
  const std::string html = html_report(in);
  EXPECT_THAT(html, HasSubstr("Entries that moved (12)"));
  EXPECT_THAT(html, HasSubstr("no intervals: no event log given (--events)"));
  EXPECT_THAT(html, HasSubstr("Not drawn: dot not run"));
  EXPECT_THAT(html, HasSubstr("3 events in the log."));
  EXPECT_THAT(html, Not(HasSubstr("Diagnostic accuracy")));  // not known: not shown
  // The accuracies the calibration used, as the text report says them.
  solvers::DiagnosticAccuracy accuracy;
  accuracy.mode = solvers::estimate_accuracy(400, 390, 5, 1.0);
  in.accuracy = accuracy;
  const std::string with = html_report(in);
  EXPECT_THAT(with, HasSubstr("Diagnostic accuracy (the probability that a report passing the "
                              "confidence gate is right): mode 0."));
  EXPECT_THAT(with, HasSubstr("from 400 audits (390 agreeing); effect 1.000 (assumed: no audit "
                              "in the log)"));
}

TEST(HtmlReport, RefusesTablesOfAnotherGraph) {
  const semantics::FmeaGraph prior = semantics::load_preset("paper-misspecified");
  semantics::FmeaGraph other("other");
  auto m = other.mode("m");
  other.cause("c").leads_to(m, 1.0);
  m.leads_to(other.effect("e", 1.0), 1.0);
  ReportInputs in;
  in.prior = &prior;
  in.calibrated = semantics::tables_from_graph(other);
  EXPECT_THROW(html_report(in), std::invalid_argument);
  in.prior = nullptr;
  EXPECT_THROW(html_report(in), std::invalid_argument);
}

TEST(DotToSvg, DrawsAGraphAsAnSvgElement) {
  const std::string svg = dot_to_svg(semantics::load_preset("paper-true").to_dot());
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  // The nodes are drawn with their labels (the SVG is long: no printing it on failure).
  EXPECT_NE(svg.find(">Slippery terrain</text>"), std::string::npos);
  EXPECT_NE(svg.find("class=\"node\""), std::string::npos);
  EXPECT_THROW(dot_to_svg("digraph { this is not dot"), std::runtime_error);
}

// A cause fanned out to `modes` modes, each into one effect (issue 30's 1 x 100,000 x 1 shape).
semantics::FmeaGraph fan(int modes) {
  semantics::FmeaGraph g;
  auto c = g.cause("c");
  auto e = g.effect("e", 1.0);
  for (int m = 0; m < modes; ++m) {
    auto mode = g.mode("m" + std::to_string(m));
    c.leads_to(mode, 1.0 / modes);
    mode.leads_to(e, 1.0);
  }
  return g;
}

// A folder put first in PATH for one test, holding a fake `dot` (a shell script), and TMPDIR
// pointed at an empty folder, to show nothing is written there.
class FakeDot : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fmea_fake_dot_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ / "bin");
    std::filesystem::create_directories(dir_ / "tmp");
    const char* path = std::getenv("PATH");
    old_path_ = path ? path : "";
    const char* tmp = std::getenv("TMPDIR");
    if (tmp) old_tmpdir_ = tmp;
    ::setenv("PATH", ((dir_ / "bin").string() + ":" + old_path_).c_str(), 1);
    ::setenv("TMPDIR", (dir_ / "tmp").c_str(), 1);
  }
  void TearDown() override {
    ::setenv("PATH", old_path_.c_str(), 1);
    if (old_tmpdir_) {
      ::setenv("TMPDIR", old_tmpdir_->c_str(), 1);
    } else {
      ::unsetenv("TMPDIR");
    }
    std::filesystem::remove_all(dir_);
  }
  void fake_dot(const std::string& script) const {
    const auto path = dir_ / "bin" / "dot";
    std::ofstream(path) << "#!/bin/sh\n" << script << "\n";
    std::filesystem::permissions(path, std::filesystem::perms::owner_all);
  }
  bool tmp_is_empty() const { return std::filesystem::is_empty(dir_ / "tmp"); }

  std::filesystem::path dir_;
  std::string old_path_;
  std::optional<std::string> old_tmpdir_;
};

TEST_F(FakeDot, ADotThatRunsPastTheTimeoutIsKilledAndLeavesNoFile) {
  fake_dot("exec sleep 60");
  DrawingLimits limits;
  limits.timeout_seconds = 0.3;
  EXPECT_THAT([&] { dot_to_svg(semantics::load_preset("paper-true").to_dot(), limits); },
              ::testing::ThrowsMessage<DrawingSkipped>(
                  HasSubstr("not drawn: Graphviz's dot did not finish within 0.3 s (stopped")));
  EXPECT_TRUE(tmp_is_empty());
  // draw_graph keeps the reason for the report instead.
  const GraphDrawing drawing = draw_graph(semantics::load_preset("paper-true"), limits);
  EXPECT_EQ(drawing.svg, "");
  EXPECT_THAT(drawing.note, HasSubstr("did not finish within 0.3 s"));
}

TEST_F(FakeDot, ADotThatStopsReadingFailsWithItsMessageNotASignal) {
  // It exits before reading a byte of a 4 MB text: the write gets EPIPE (no SIGPIPE kills the
  // test), and dot's message is reported.
  fake_dot("echo 'Error: syntax error in line 1' >&2; exit 3");
  const std::string big = "digraph {\n" + std::string(4 << 20, ' ') + "}\n";
  EXPECT_THAT([&] { dot_to_svg(big); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  HasSubstr("dot -Tsvg failed (exit status 3): Error: syntax error in line 1")));
}

TEST_F(FakeDot, AGraphAboveTheLimitIsNotDrawnAndDotIsNotStarted) {
  fake_dot("touch " + (dir_ / "started").string() + "; cat");
  const GraphDrawing drawing = draw_graph(fan(3000));
  EXPECT_EQ(drawing.svg, "");
  EXPECT_THAT(drawing.note,
              HasSubstr("the graph has 3,002 nodes (1 cause, 3,000 modes, 1 effect) and 6,000 "
                        "links, more than the 2,500 nodes and links Graphviz lays out in "
                        "reasonable time; the tables below hold every entry"));
  // dot_to_svg's own guard counts the DOT text's statements.
  DrawingLimits limits;
  limits.max_elements = 10;
  EXPECT_THAT([&] { dot_to_svg(semantics::load_preset("paper-true").to_dot(), limits); },
              ::testing::ThrowsMessage<DrawingSkipped>(
                  HasSubstr("statements (nodes and links), more than the 10 Graphviz lays out")));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "started"));
}

TEST(DrawGraph, AGraphWithinTheLimitIsDrawnAndTheReportSaysWhyOneIsNot) {
  const semantics::FmeaGraph graph = semantics::load_preset("paper-true");
  const GraphDrawing drawing = draw_graph(graph);
  EXPECT_EQ(drawing.svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(drawing.note, "");
  // Just above the limit: not drawn, and the page carries the note where the graph would be.
  const semantics::FmeaGraph big = fan(834);  // 836 nodes + 1,668 links = 2,504
  const GraphDrawing none = draw_graph(big);
  EXPECT_EQ(none.svg, "");
  ReportInputs in;
  in.prior = &big;
  in.calibrated = semantics::tables_from_graph(big);
  in.graph_note = none.note;
  EXPECT_THAT(html_report(in),
              HasSubstr("Not drawn: the graph has 836 nodes (1 cause, 834 modes, 1 effect) and "
                        "1,668 links, more than the 2,500"));
}

}  // namespace
}  // namespace fmea::report
