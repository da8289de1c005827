#include "fmea/report/html_report.hpp"

#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/tables.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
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

}  // namespace
}  // namespace fmea::report
