// EventStatistics (aggregation, gating, add/remove) and the event log as the calibrator loads it:
// parse + validate + aggregate, bad lines with their line numbers, --skip-bad counts, and the
// fast line scanner of semantics/src/events.cpp against the full JSON parser.
#include "fmea/solvers/event_statistics.hpp"

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"
#include "solvers_test_util.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace fmea::solvers {
namespace {

using semantics::Event;
using semantics::EventLog;
using semantics::EventLogOptions;
using semantics::Schema;
using semantics::Tables;
using semantics::Vector;
using testing::make_scenario;

class Statistics : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override { scenario_ = make_scenario(GetParam()); }
  const Tables& truth() const { return scenario_.truth; }
  testing::Scenario scenario_;
};

TEST_P(Statistics, CountsEveryPatternOfUsedEvents) {
  semantics::DiagnosticModel d;
  d.mode_observed = 0.7;
  d.effect_observed = 0.8;
  const auto events = semantics::simulate_events(truth(), 5000, 1, d);
  const EventGating gating;  // tau_conf 0.5
  const EventStatistics s = aggregate(events, truth().schema, gating);

  std::map<std::tuple<int, int, int>, int> expected;
  std::size_t gated = 0, uninformative = 0;
  for (const Event& e : events) {
    if (e.confidence < gating.tau_conf) {
      ++gated;
    } else if (e.mode < 0 && e.effect < 0) {
      ++uninformative;
    } else {
      ++expected[{e.cause, e.mode, e.effect}];
    }
  }
  EXPECT_EQ(s.num_events(), events.size());
  EXPECT_EQ(s.num_gated_out(), gated);
  EXPECT_EQ(s.num_uninformative(), uninformative);
  EXPECT_EQ(s.num_used(), events.size() - gated);
  EXPECT_EQ(s.num_belief_events(), 0u);
  for (int c = 0; c < truth().num_causes(); ++c) {
    for (int m = -1; m < truth().num_modes(); ++m) {
      for (int e = -1; e < truth().num_effects(); ++e) {
        if (m < 0 && e < 0) continue;
        const auto it = expected.find({c, m, e});
        const int n = it == expected.end() ? 0 : it->second;
        EXPECT_EQ(s.events_in(c, m, e), static_cast<std::uint32_t>(n)) << c << " " << m << " " << e;
        EXPECT_EQ(s.count(c, m, e), static_cast<double>(n));
      }
    }
  }
}

TEST_P(Statistics, GateIsConfidenceAtLeastTau) {
  Event e;
  e.cause = 0;
  e.mode = 0;
  EventStatistics s(truth().schema, EventGating{0.5, false});
  e.confidence = 0.5;
  s.add(e);
  e.confidence = std::nextafter(0.5, 0.0);
  s.add(e);
  EXPECT_EQ(s.num_gated_out(), 1u);
  EXPECT_EQ(s.count(0, 0, -1), 1.0);
}

TEST_P(Statistics, WeightsByConfidenceWhenAsked) {
  const auto events = semantics::simulate_events(truth(), 2000, 2, semantics::DiagnosticModel{});
  const EventStatistics s = aggregate(events, truth().schema, EventGating{0.0, true});
  double expected = 0.0, total = 0.0;
  for (const Event& e : events) {
    if (e.cause == 0 && e.mode == 0 && e.effect >= 0) expected += e.confidence * (e.effect == 0);
  }
  for (const Event& e : events) total += e.confidence;
  EXPECT_NEAR(s.count(0, 0, 0), expected, 1e-9);
  double sum = 0.0;
  for (int c = 0; c < truth().num_causes(); ++c) {
    for (int m = -1; m < truth().num_modes(); ++m) {
      for (int e = -1; e < truth().num_effects(); ++e) sum += s.count(c, m, e);
    }
  }
  EXPECT_NEAR(sum, total, 1e-9 * total);
}

TEST_P(Statistics, OneHotBeliefIsAKnownCauseAndEqualBeliefsShareAPattern) {
  const int nc = truth().num_causes();
  EventStatistics s(truth().schema);
  Event one_hot;
  one_hot.cause_belief = Vector::Zero(nc);
  one_hot.cause_belief[nc - 1] = 1.0;
  one_hot.mode = 0;
  s.add(one_hot);
  EXPECT_EQ(s.count(nc - 1, 0, -1), 1.0);
  EXPECT_EQ(s.num_belief_events(), 0u);

  Event spread = one_hot;
  spread.cause_belief = Vector::Constant(nc, 1.0 / nc);
  s.add(spread);
  s.add(spread);
  spread.effect = 0;
  s.add(spread);
  EXPECT_EQ(s.num_belief_events(), 3u);
  ASSERT_EQ(s.belief_patterns().size(), 2u);
  for (const BeliefPattern& p : s.belief_patterns()) {
    EXPECT_EQ(p.belief.size(), static_cast<std::size_t>(nc));
    EXPECT_EQ(p.events, p.effect < 0 ? 2u : 1u);
    EXPECT_EQ(p.weight, p.effect < 0 ? 2.0 : 1.0);
  }
}

TEST_P(Statistics, RemoveUndoesAddInAnyOrder) {
  semantics::DiagnosticModel d;
  d.mode_observed = 0.6;
  auto events = semantics::simulate_events(truth(), 600, 3, d);
  auto beliefs = testing::belief_events(truth(), 300, 4, 0.7, d);
  events.insert(events.end(), beliefs.begin(), beliefs.end());
  events.insert(events.end(), beliefs.begin(), beliefs.begin() + 50);  // repeated patterns
  EventStatistics s(truth().schema, EventGating{0.3, true});
  s.add(events);
  std::mt19937_64 rng(5);
  std::shuffle(events.begin(), events.end(), rng);
  const std::size_t half = events.size() / 2;
  for (std::size_t i = 0; i < half; ++i) s.remove(events[i]);
  const EventStatistics rest = aggregate(
      std::vector<Event>(events.begin() + static_cast<long>(half), events.end()),
      truth().schema, EventGating{0.3, true});
  EXPECT_EQ(s.num_events(), rest.num_events());
  EXPECT_EQ(s.num_gated_out(), rest.num_gated_out());
  EXPECT_EQ(s.num_belief_events(), rest.num_belief_events());
  EXPECT_EQ(s.belief_patterns().size(), rest.belief_patterns().size());
  for (std::size_t i = half; i < events.size(); ++i) s.remove(events[i]);
  EXPECT_EQ(s.num_events(), 0u);
  EXPECT_EQ(s.num_gated_out(), 0u);
  EXPECT_EQ(s.num_uninformative(), 0u);
  EXPECT_TRUE(s.belief_patterns().empty());
  for (int c = 0; c < truth().num_causes(); ++c) {
    for (int m = -1; m < truth().num_modes(); ++m) {
      for (int e = -1; e < truth().num_effects(); ++e) {
        EXPECT_EQ(s.count(c, m, e), 0.0);  // exactly, whatever the rounding of the weights
      }
    }
  }
}

TEST_P(Statistics, RejectsEventsThatDoNotFitAndRemovalOfUnknownEvents) {
  EventStatistics s(truth().schema);
  auto message = [&](const Event& e) {
    try {
      s.add(e);
    } catch (const std::invalid_argument& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  Event e;
  e.cause = truth().num_causes();
  EXPECT_NE(message(e).find("cause " + std::to_string(truth().num_causes())), std::string::npos);
  e.cause = 0;
  e.mode = truth().num_modes();
  EXPECT_NE(message(e).find("mode"), std::string::npos);
  e.mode = 0;
  e.confidence = 1.5;
  EXPECT_NE(message(e).find("confidence 1.5"), std::string::npos);
  e.confidence = 1.0;
  e.cause = -1;
  e.cause_belief = Vector::Constant(truth().num_causes(), 0.6);
  EXPECT_NE(message(e).find("sums to"), std::string::npos);
  EXPECT_EQ(s.num_events(), 0u);
  e.cause = 0;
  e.cause_belief = Vector();
  EXPECT_THROW(s.remove(e), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Shapes, Statistics, ::testing::ValuesIn(testing::scenario_names()),
                         [](const auto& info) { return info.param; });

// ---- The event log, end to end ----------------------------------------------------------------

class TempFile {
 public:
  explicit TempFile(const std::string& name)
      : path_((std::filesystem::temp_directory_path() /
               (name + "." + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                "." + std::to_string(reinterpret_cast<std::uintptr_t>(this))))
                  .string()) {}
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(EventLog, LoadingAndAggregatingGivesTheStatisticsOfTheEvents) {
  const Tables truth = testing::paper_true();
  semantics::DiagnosticModel d;
  d.mode_observed = 0.8;
  auto events = semantics::simulate_events(truth, 3000, 9, d);
  const auto beliefs = testing::belief_events(truth, 500, 10, 0.6, d);
  events.insert(events.end(), beliefs.begin(), beliefs.end());
  TempFile file("events.jsonl");
  semantics::save_event_log(file.path(), truth.schema, events);
  const EventLog log = semantics::load_event_log(file.path(), truth.schema);
  ASSERT_EQ(log.events.size(), events.size());
  EXPECT_EQ(log.events, events);  // the writer prints doubles exactly
  const EventStatistics a = aggregate(log.events, truth.schema);
  const EventStatistics b = aggregate(events, truth.schema);
  EXPECT_EQ(a.num_gated_out(), b.num_gated_out());
  EXPECT_EQ(a.num_belief_events(), b.num_belief_events());
  for (int m = -1; m < truth.num_modes(); ++m) EXPECT_EQ(a.count(2, m, 1), b.count(2, m, 1));
}

TEST(EventLog, LoadingAFileReadsAsParsingItsText) {
  // load_event_log reads in 1 MiB chunks: a 3 MB log with a line longer than a chunk, lines
  // across chunk boundaries, blank lines, CRLF endings, no final newline, and a bad line far in.
  const Tables truth = testing::paper_true();
  const auto events = semantics::simulate_events(truth, 25000, 12, semantics::DiagnosticModel{});
  std::string text;
  for (std::size_t i = 0; i < events.size(); ++i) {
    text += semantics::format_event(truth.schema, events[i]);
    text += i % 7 == 0 ? "\r\n" : "\n";
    if (i % 1000 == 0) text += "\n  \n";
    if (i == 9000) {
      text += R"({"cause":"low_battery","note":")" + std::string(1500000, 'x') + "\"}\n";
    }
    if (i == 20000) text += R"({"cause":"low_battery","mode":"nap"})" "\n";
  }
  text += semantics::format_event(truth.schema, events[0]);  // no final newline
  TempFile file("chunks.jsonl");
  semantics::write_file_atomic(file.path(), text);
  EventLogOptions options;
  options.skip_bad = true;
  const EventLog loaded = semantics::load_event_log(file.path(), truth.schema, options);
  const EventLog parsed = semantics::parse_event_log(text, truth.schema, options, file.path());
  EXPECT_EQ(loaded.events, parsed.events);
  EXPECT_EQ(loaded.events.size(), events.size() + 2);
  EXPECT_EQ(loaded.lines_read, parsed.lines_read);
  EXPECT_EQ(loaded.first_errors, parsed.first_errors);
  ASSERT_EQ(loaded.first_errors.size(), 1u);
  // Line of the bad event: 20001 events, 21 pairs of blank lines and the long line before it.
  EXPECT_NE(loaded.first_errors[0].find(":" + std::to_string(20001 + 2 * 21 + 1 + 1) + ": unknown mode"),
            std::string::npos)
      << loaded.first_errors[0];
}

Schema paper_schema() { return testing::paper_true().schema; }

std::string error_of(const std::string& text) {
  try {
    semantics::parse_event_log(text, paper_schema(), {}, "log.jsonl");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no error";
}

TEST(EventLog, ABadLineIsAnErrorNamingTheLineAndTheProblem) {
  const std::string good = R"({"cause":"slippery_terrain","mode":"slip","confidence":0.9})";
  auto at_line_3 = [&](const std::string& bad) { return error_of(good + "\n\n" + bad + "\n" + good); };
  EXPECT_EQ(at_line_3(R"({"cause":"slippery_terrain","mode":"skid"})"),
            "log.jsonl:3: unknown mode \"skid\"");
  EXPECT_EQ(at_line_3(R"({"cause":"ice","mode":"slip"})"), "log.jsonl:3: unknown cause \"ice\"");
  EXPECT_EQ(at_line_3(R"({"mode":"slip"})"),
            "log.jsonl:3: no \"cause\" and no \"cause_belief\"");
  EXPECT_EQ(at_line_3(R"({"cause":"loose_gravel","mode":"slip","confidence":1.2})"),
            "log.jsonl:3: confidence 1.2 is outside [0, 1]");
  EXPECT_EQ(at_line_3(R"({"cause_belief":{"loose_gravel":0.5,"low_battery":0.4},"mode":"slip"})"),
            "log.jsonl:3: cause_belief sums to 0.9, expected 1");
  EXPECT_EQ(at_line_3(R"({"cause":"loose_gravel","mode":"slip",)").rfind("log.jsonl:3: malformed JSON", 0),
            0u);
  EXPECT_EQ(error_of(good + "\n" + good), "no error");
}

TEST(EventLog, SkipBadCountsTheBadLinesByKindWithTheirLineNumbers) {
  const std::string good = R"({"cause":"low_battery","mode":"stall","effect":"delay"})";
  const std::string text = good + "\n" + R"({"cause":"low_battery","mode":"nap"})" + "\n" + good +
                           "\n" + R"({"cause":"low_battery","confidence":-0.1})" + "\n" +
                           "not json\n" + R"({"effect":"delay"})" + "\n" +
                           R"({"cause":"x","mode":"stall"})" + "\n" + good + "\n";
  EventLogOptions options;
  options.skip_bad = true;
  const EventLog log = semantics::parse_event_log(text, paper_schema(), options, "f.jsonl");
  EXPECT_EQ(log.lines_read, 8u);
  EXPECT_EQ(log.events.size(), 3u);
  EXPECT_EQ(log.bad_lines, 5u);
  EXPECT_EQ(log.bad_by_kind.at("unknown id"), 2u);
  EXPECT_EQ(log.bad_by_kind.at("bad confidence"), 1u);
  EXPECT_EQ(log.bad_by_kind.at("malformed JSON"), 1u);
  EXPECT_EQ(log.bad_by_kind.at("no cause"), 1u);
  ASSERT_EQ(log.first_errors.size(), 5u);
  EXPECT_EQ(log.first_errors[0].rfind("f.jsonl:2: ", 0), 0u);
  EXPECT_EQ(log.first_errors[1].rfind("f.jsonl:4: ", 0), 0u);
  EXPECT_EQ(log.first_errors[2].rfind("f.jsonl:5: ", 0), 0u);
  EXPECT_EQ(log.first_errors[3].rfind("f.jsonl:6: ", 0), 0u);
  EXPECT_EQ(log.first_errors[4].rfind("f.jsonl:7: ", 0), 0u);
}

// The log reader scans common flat lines itself and hands every other line to the full JSON
// parser. A line with an array under an unknown key always goes to the full parser, and the key
// is ignored either way, so each line must read the same with and without that key: same event,
// or rejected in both cases with the same kind of problem.
std::string force_full_parser(const std::string& line) {
  const auto brace = line.find('{');
  if (brace == std::string::npos) return line;
  const auto next = line.find_first_not_of(" \t\r", brace + 1);
  const bool empty_object = next != std::string::npos && line[next] == '}';
  return line.substr(0, brace + 1) + "\"zz_force\":[0]" + (empty_object ? "" : ",") +
         line.substr(brace + 1);
}

struct Outcome {
  bool ok = false;
  Event event;
  std::string kind;
};

Outcome read_line(const std::string& line) {
  EventLogOptions options;
  options.skip_bad = true;
  const EventLog log = semantics::parse_event_log(line, paper_schema(), options);
  Outcome o;
  o.ok = log.bad_lines == 0 && log.events.size() == 1;
  if (o.ok) o.event = log.events[0];
  if (!log.bad_by_kind.empty()) o.kind = log.bad_by_kind.begin()->first;
  return o;
}

TEST(EventLog, FastScannerReadsLinesExactlyAsTheJsonParser) {
  std::vector<std::string> lines = {
      R"({"cause":"slippery_terrain","mode":"slip","effect":"delay","confidence":0.93})",
      R"(  { "t" : 12 , "episode":3,"agent":0, "cause" : "loose_gravel", "mode": null })",
      R"({"cause":"low_battery","effect":"abort","confidence":1})",
      R"({"cause":"low_battery","effect":"abort","confidence":0})",
      R"({"cause":"low_battery","mode":"stall","confidence":null,"note":"x","ok":true})",
      R"({"cause_belief":{"slippery_terrain":0.25,"loose_gravel":0.75},"mode":"slip"})",
      R"({"cause_belief":{"low_battery":1},"effect":"delay","confidence":5e-1})",
      R"({"cause":"low_battery","mode":"stall","confidence":0.1E+1})",
      R"({"cause":"low_battery","mode":"stall","t":-0,"agent":-7})",
      "{\"cause\":\"low_battery\",\"mode\":\"stall\"}\r",
      R"({"cause":"low\u005fbattery","mode":"stall"})",
      R"({"cause":"low_battery","mode":"stall","t":2147483648})",
      R"({"cause":"low_battery","mode":"stall","t":1.0})",
      R"({"cause":"low_battery","mode":"stall","t":01})",
      R"({"cause":"low_battery","mode":"stall","confidence":.5})",
      R"({"cause":"low_battery","mode":"stall","confidence":1e400})",
      R"({"cause":"low_battery","mode":"stall","cause":"loose_gravel"})",
      R"({"cause":"low_battery","cause_belief":{"low_battery":1}})",
      R"({"cause_belief":{"low_battery":0.5,"low_battery":0.5}})",
      R"({"cause_belief":{}})",
      R"({"cause":"low_battery","mode":"stall"} x)",
      R"({"cause":"low_battery","mode":"stall",})",
      R"({"cause":"low_battery","mode":"Stall"})",
      R"({"cause":"low_battery","mode":3})",
      R"({"cause":"low_battery","extra":{"a":1}})",
      R"({"cause":"low_battery","mode":"stall","confidence":"high"})",
      "[1,2]",
  };
  // Random byte mutations of valid lines reach the corners no list does.
  std::mt19937_64 rng(17);
  const std::string alphabet = "{}[]:,\"\\ 0123456789.eE+-nulltruefalse_abcsxyz";
  const auto base = lines;
  for (int i = 0; i < 4000; ++i) {
    std::string line = base[static_cast<std::size_t>(i) % 10];
    const int edits = 1 + static_cast<int>(rng() % 3);
    for (int k = 0; k < edits; ++k) {
      const std::size_t pos = rng() % line.size();
      const char c = alphabet[rng() % alphabet.size()];
      switch (rng() % 3) {
        case 0: line[pos] = c; break;
        case 1: line.insert(pos, 1, c); break;
        default: line.erase(pos, 1); break;
      }
    }
    if (!line.empty()) lines.push_back(line);
  }
  int accepted = 0;
  for (const std::string& line : lines) {
    const Outcome fast = read_line(line);
    const Outcome full = read_line(force_full_parser(line));
    ASSERT_EQ(fast.ok, full.ok) << line;
    if (fast.ok) {
      ++accepted;
      EXPECT_EQ(fast.event, full.event) << line;
    } else if (line.find('{') != std::string::npos) {
      EXPECT_EQ(fast.kind, full.kind) << line;
    }
  }
  EXPECT_GT(accepted, 100);
}

}  // namespace
}  // namespace fmea::solvers
