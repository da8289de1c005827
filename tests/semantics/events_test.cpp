#include "fmea/semantics/events.hpp"

#include "fmea/semantics/json_io.hpp"
#include "test_graphs.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

Tables paper_tables() { return tables_from_graph(load_preset("paper-true")); }

// What parse_event_log throws for `text` (a test failure if it does not throw runtime_error).
std::string log_error(const std::string& text, const Schema& schema,
                      const std::string& source = "events.jsonl") {
  try {
    parse_event_log(text, schema, {}, source);
  } catch (const std::runtime_error& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected std::runtime_error, got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected std::runtime_error for: " << text;
  return "";
}

// |count/n - p| within 5 binomial standard deviations (exactly 0 when p is 0).
void expect_frequency(double count, double n, double p, const std::string& what) {
  const double sigma = std::sqrt(p * (1.0 - p) / n);
  EXPECT_NEAR(count / n, p, 5.0 * sigma + 1e-12) << what << " (n = " << n << ")";
}

TEST(Events, ParsesTheDocumentedLine) {
  const Schema schema = paper_tables().schema;
  const EventLog log = parse_event_log(
      R"({"episode": 3, "t": 12, "agent": 0, "cause": "slippery_terrain", "mode": "slip", "effect": "delay", "confidence": 0.93})",
      schema);
  ASSERT_EQ(log.events.size(), 1u);
  const Event& e = log.events[0];
  EXPECT_EQ(e.episode, 3);
  EXPECT_EQ(e.t, 12);
  EXPECT_EQ(e.agent, 0);
  EXPECT_EQ(e.cause, 0);
  EXPECT_EQ(e.cause_belief.size(), 0);
  EXPECT_EQ(e.mode, 0);
  EXPECT_EQ(e.effect, 0);
  EXPECT_EQ(e.confidence, 0.93);
  EXPECT_EQ(log.lines_read, 1u);
  EXPECT_EQ(log.bad_lines, 0u);
}

TEST(Events, OptionalFieldsAndBeliefs) {
  const Schema schema = paper_tables().schema;
  const std::string text =
      "{\"cause\": \"low_battery\", \"mode\": null, \"effect\": \"abort\"}\n"
      "\n"
      "   \n"
      "{\"cause_belief\": {\"loose_gravel\": 0.25, \"low_visibility\": 0.75}, \"mode\": "
      "\"stall\", \"confidence\": 0}\r\n"
      "{\"cause\": \"comm_interference\", \"confidence\": 1, \"episode\": null}";
  const EventLog log = parse_event_log(text, schema);
  ASSERT_EQ(log.events.size(), 3u);
  EXPECT_EQ(log.lines_read, 3u);
  const Event& a = log.events[0];
  EXPECT_EQ(a.cause, 5);
  EXPECT_EQ(a.mode, -1);
  EXPECT_EQ(a.effect, 3);
  EXPECT_EQ(a.confidence, 1.0);  // default
  EXPECT_EQ(a.episode, -1);
  EXPECT_EQ(a.t, -1);
  EXPECT_EQ(a.agent, -1);
  const Event& b = log.events[1];
  EXPECT_EQ(b.cause, -1);
  ASSERT_EQ(b.cause_belief.size(), 6);
  EXPECT_EQ(b.cause_belief, (Vector(6) << 0.0, 0.25, 0.0, 0.75, 0.0, 0.0).finished());
  EXPECT_EQ(b.mode, 2);
  EXPECT_EQ(b.effect, -1);
  EXPECT_EQ(b.confidence, 0.0);
  EXPECT_EQ(log.events[2].cause, 4);
  EXPECT_EQ(log.events[2].mode, -1);
  EXPECT_EQ(log.events[2].episode, -1);
}

// Events with every combination of fields, for the round trip.
std::vector<Event> assorted_events(const Tables& t, std::uint64_t seed) {
  DiagnosticModel d;
  d.mode_observed = 0.7;
  d.effect_observed = 0.6;
  std::vector<Event> events = simulate_events(t, 200, seed, d);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < events.size(); ++i) {
    Event& e = events[i];
    if (i % 3 == 0) e.episode = static_cast<int>(i / 3);
    if (i % 4 == 0) e.agent = static_cast<int>(i % 7);
    if (i % 5 == 0) e.t = -1;
    if (i % 6 == 0) {
      e.cause = -1;
      e.cause_belief = testing::random_prior(t.num_causes(), seed + i);
      if (i % 12 == 0) {
        e.cause_belief[0] = 0.0;
        e.cause_belief /= e.cause_belief.sum();
      }
    }
    if (i % 11 == 0) e.confidence = u(rng) * 1e-9;
  }
  return events;
}

TEST(Events, FormatParseRoundTrip) {
  for (const Tables& t : {paper_tables(), testing::random_tables(30, 20, 10, 4, 0.4)}) {
    const std::vector<Event> events = assorted_events(t, 9);
    std::string text;
    for (const auto& e : events) {
      const std::string line = format_event(t.schema, e);
      EXPECT_EQ(line.find('\n'), std::string::npos);
      EXPECT_TRUE(nlohmann::json::parse(line).is_object());
      text += line + "\n";
    }
    const EventLog log = parse_event_log(text, t.schema);
    ASSERT_EQ(log.events.size(), events.size());
    for (std::size_t i = 0; i < events.size(); ++i) {
      EXPECT_TRUE(log.events[i] == events[i])
          << "line " << i + 1 << ": " << format_event(t.schema, events[i]);
      EXPECT_EQ(format_event(t.schema, log.events[i]), format_event(t.schema, events[i]));
    }
  }
}

// An audit's finding (confirmed_mode / confirmed_effect) is read by the fast scanner and the full
// parser alike, written only when present, and refused when it names an unknown id.
TEST(Events, AuditedEventsRoundTrip) {
  const Tables t = paper_tables();
  const std::string plain =
      R"({"cause":"slippery_terrain","mode":"slip","effect":"delay","confidence":0.9,)"
      R"("confirmed_mode":"collision","confirmed_effect":"damage"})";
  // The same line with an escape, which only the full parser reads.
  const std::string escaped =
      R"({"cause":"slippery_terrain","mode":"slip","effect":"delay","confidence":0.9,)"
      R"("confirmed_mode":"collision","confirmed_effect":"damage"})";
  for (const std::string& line : {plain, escaped}) {
    const EventLog log = parse_event_log(line + "\n", t.schema);
    ASSERT_EQ(log.events.size(), 1u);
    const Event& e = log.events[0];
    EXPECT_EQ(e.confirmed_mode, *t.schema.mode_index("collision"));
    EXPECT_EQ(e.confirmed_effect, *t.schema.effect_index("damage"));
    EXPECT_EQ(e.mode, *t.schema.mode_index("slip"));
    const std::string written = format_event(t.schema, e);
    EXPECT_THAT(written, HasSubstr(R"("confirmed_mode":"collision")"));
    EXPECT_TRUE(parse_event_log(written + "\n", t.schema).events[0] == e);
  }
  Event unaudited;
  unaudited.cause = 0;
  EXPECT_EQ(format_event(t.schema, unaudited).find("confirmed"), std::string::npos);
  EXPECT_THAT(log_error(R"({"cause":"slippery_terrain","confirmed_mode":"fire"})" "\n", t.schema),
              HasSubstr("events.jsonl:1: unknown mode \"fire\""));
}

// Audits are drawn from a generator of their own: the reports are those of an unaudited log.
TEST(Events, SimulatedAuditsLeaveTheReportsAlone) {
  const Tables t = paper_tables();
  DiagnosticModel d;
  const auto plain = simulate_events(t, 4000, 5, d);
  d.audit_fraction = 0.25;
  const auto audited = simulate_events(t, 4000, 5, d);
  ASSERT_EQ(plain.size(), audited.size());
  int audits = 0;
  for (std::size_t i = 0; i < plain.size(); ++i) {
    EXPECT_EQ(plain[i].mode, audited[i].mode);
    EXPECT_EQ(plain[i].effect, audited[i].effect);
    EXPECT_EQ(plain[i].confidence, audited[i].confidence);
    EXPECT_EQ(plain[i].confirmed_mode, -1);
    if (audited[i].confirmed_mode >= 0) {
      ++audits;
      EXPECT_GE(audited[i].confirmed_effect, 0);
    }
  }
  expect_frequency(audits, 4000, 0.25, "audited events");
  d.audit_fraction = 1.5;
  EXPECT_THROW(simulate_events(t, 10, 5, d), std::invalid_argument);
}

// A JSON string for `id`, sometimes with one character written as a \u escape.
std::string quoted(const std::string& id, std::mt19937_64& rng) {
  std::string out = "\"";
  const std::size_t escaped =
      std::uniform_int_distribution<int>(0, 3)(rng) == 0 ? rng() % id.size() : id.size();
  for (std::size_t i = 0; i < id.size(); ++i) {
    if (i == escaped) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(id[i]));
      out += buf;
    } else {
      out += id[i];
    }
  }
  return out + "\"";
}

// One of several JSON spellings of `v`, each denoting exactly v.
std::string spelled(double v, std::mt19937_64& rng) {
  char buf[64];
  switch (std::uniform_int_distribution<int>(0, 3)(rng)) {
    case 0:
      return nlohmann::json(v).dump();
    case 1:
      std::snprintf(buf, sizeof buf, "%.17g", v);
      break;
    case 2:
      std::snprintf(buf, sizeof buf, "%.17e", v);
      break;
    default:
      std::snprintf(buf, sizeof buf, "%.17E", v);
      break;
  }
  // %g prints 1.0 as "1", an integer token that JSON reads as the same number.
  return buf;
}

// Lines in many spellings (key order, whitespace, number forms, escapes, nulls, extra keys)
// parse to the event they spell.
TEST(Events, EverySpellingOfALineParsesTheSame) {
  for (const Tables& t : {paper_tables(), testing::random_tables(30, 20, 10, 4, 0.4)}) {
    const Schema& schema = t.schema;
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    auto coin = [&](double p) { return u(rng) < p; };
    const char* spaces[] = {"", " ", "  ", "\t", " \t "};
    auto ws = [&] { return std::string(spaces[rng() % 5]); };
    std::vector<Event> expected;
    std::string text;
    for (int i = 0; i < 3000; ++i) {
      Event e;
      std::vector<std::string> fields;
      auto field = [&](const std::string& key, const std::string& value) {
        fields.push_back(ws() + "\"" + key + "\"" + ws() + ":" + ws() + value + ws());
      };
      if (coin(0.5)) field("episode", std::to_string(e.episode = static_cast<int>(rng() % 1000)));
      if (coin(0.2)) field("episode", "null");
      if (coin(0.5)) field("t", std::to_string(e.t = static_cast<int>(rng() % 100000)));
      if (coin(0.5)) field("agent", std::to_string(e.agent = static_cast<int>(rng() % 8)));
      if (coin(0.7)) {
        e.cause = static_cast<int>(rng() % schema.num_causes());
        field("cause", quoted(schema.cause_ids[e.cause], rng));
        if (coin(0.2)) field("cause_belief", "null");
      } else {
        if (coin(0.3)) field("cause", "null");
        e.cause_belief = Vector::Zero(schema.num_causes());
        std::string belief = "{";
        const int k = 1 + static_cast<int>(rng() % 3);
        std::set<int> used;
        while (static_cast<int>(used.size()) < k)
          used.insert(static_cast<int>(rng() % schema.num_causes()));
        // Dyadic weights sum to exactly 1.
        int left = static_cast<int>(used.size());
        double rest = 1.0;
        for (int c : used) {
          const double p = --left == 0 ? rest : rest / 2;
          rest -= p;
          e.cause_belief[c] = p;
          if (belief.size() > 1) belief += ",";
          belief += ws() + quoted(schema.cause_ids[c], rng) + ws() + ":" + ws() + spelled(p, rng);
        }
        field("cause_belief", belief + ws() + "}");
      }
      if (coin(0.8)) {
        e.mode = static_cast<int>(rng() % schema.num_modes());
        field("mode", quoted(schema.mode_ids[e.mode], rng));
      } else if (coin(0.5)) {
        field("mode", "null");
      }
      if (coin(0.8)) {
        e.effect = static_cast<int>(rng() % schema.num_effects());
        field("effect", quoted(schema.effect_ids[e.effect], rng));
      } else if (coin(0.5)) {
        field("effect", "null");
      }
      if (coin(0.8)) {
        e.confidence = coin(0.1) ? static_cast<double>(rng() % 2) : u(rng);
        field("confidence", spelled(e.confidence, rng));
      } else if (coin(0.5)) {
        field("confidence", "null");
      }
      if (coin(0.2)) field("note", quoted("seen_by_operator", rng));
      if (coin(0.1)) field("flag", coin(0.5) ? "true" : "false");
      if (coin(0.1)) field("score", spelled(u(rng) * 1e6, rng));
      std::shuffle(fields.begin(), fields.end(), rng);
      // A key given twice ("episode" and its null) has no defined meaning; drop such lines.
      std::set<std::string> keys;
      bool repeated = false;
      for (const auto& f : fields) {
        const auto q1 = f.find('"');
        repeated |= !keys.insert(f.substr(q1, f.find('"', q1 + 1) - q1)).second;
      }
      if (repeated) continue;
      std::string line = ws() + "{";
      for (std::size_t k = 0; k < fields.size(); ++k) line += (k ? "," : "") + fields[k];
      line += "}" + ws() + (coin(0.1) ? "\r" : "");
      text += line + "\n";
      expected.push_back(e);
    }
    const EventLog log = parse_event_log(text, schema);
    ASSERT_EQ(log.events.size(), expected.size());
    std::istringstream lines(text);
    std::string line;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      std::getline(lines, line);
      EXPECT_TRUE(log.events[i] == expected[i])
          << "line " << i + 1 << ": " << line
          << "\nparsed:   " << format_event(schema, log.events[i])
          << "\nexpected: " << format_event(schema, expected[i]);
    }
  }
}

TEST(Events, FormatWritesTheDocumentedFields) {
  const Tables t = paper_tables();
  Event e;
  e.episode = 3;
  e.t = 12;
  e.agent = 0;
  e.cause = 0;
  e.mode = 0;
  e.effect = -1;
  e.confidence = 0.93;
  const auto j = nlohmann::json::parse(format_event(t.schema, e));
  EXPECT_EQ(j["episode"], 3);
  EXPECT_EQ(j["t"], 12);
  EXPECT_EQ(j["agent"], 0);
  EXPECT_EQ(j["cause"], "slippery_terrain");
  EXPECT_EQ(j["mode"], "slip");
  EXPECT_TRUE(j["effect"].is_null());
  EXPECT_EQ(j["confidence"], 0.93);
  EXPECT_FALSE(j.contains("cause_belief"));
  Event absent;
  absent.cause = 2;
  const auto k = nlohmann::json::parse(format_event(t.schema, absent));
  EXPECT_FALSE(k.contains("episode"));
  EXPECT_FALSE(k.contains("t"));
  EXPECT_FALSE(k.contains("agent"));
  EXPECT_EQ(k["cause"], "obstacle_dense_corridor");
}

TEST(Events, EqualityComparesEveryField) {
  Event a;
  a.cause = 1;
  a.mode = 2;
  Event b = a;
  EXPECT_TRUE(a == b);
  b.confidence = 0.5;
  EXPECT_FALSE(a == b);
  b = a;
  b.agent = 1;
  EXPECT_FALSE(a == b);
  b = a;
  b.cause = -1;
  b.cause_belief = Vector::Zero(3);
  EXPECT_FALSE(a == b);
  Event c = b, d = b;
  d.cause_belief[1] = 1.0;
  EXPECT_FALSE(c == d);
}

TEST(Events, EachBadLineIsAnErrorWithSourceAndLine) {
  const Schema schema = paper_tables().schema;
  const std::string good = R"({"cause": "loose_gravel", "mode": "slip", "effect": "delay"})";
  struct Case {
    std::string line;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {R"({"cause": "loose_gravel", "mode": "slip")", "malformed JSON"},
      {R"(not json)", "malformed JSON"},
      {R"([1, 2])", "expected a JSON object"},
      {R"({"cause": "quicksand"})", "unknown cause \"quicksand\""},
      {R"({"cause": "loose_gravel", "mode": "skid"})", "unknown mode \"skid\""},
      {R"({"cause": "loose_gravel", "effect": "fire"})", "unknown effect \"fire\""},
      {R"({"cause_belief": {"loose_gravel": 0.5, "mud": 0.5}})",
       "unknown cause \"mud\" in cause_belief"},
      {R"({"cause_belief": {"loose_gravel": 0.5, "low_battery": 0.4}})",
       "cause_belief sums to 0.9, expected 1"},
      {R"({"cause_belief": {"loose_gravel": 1.5, "low_battery": -0.5}})",
       "cause_belief[\"low_battery\"] must be a number >= 0"},
      {R"({"cause_belief": [0.5, 0.5]})", "\"cause_belief\" must be {\"id\": p, ...}"},
      {R"({"cause": "loose_gravel", "confidence": 1.5})", "confidence 1.5 is outside [0, 1]"},
      {R"({"cause": "loose_gravel", "confidence": -0.1})", "confidence -0.1 is outside [0, 1]"},
      {R"({"cause": "loose_gravel", "confidence": "high"})", "\"confidence\" must be a number"},
      {R"({"mode": "slip", "effect": "delay"})", "no \"cause\" and no \"cause_belief\""},
      {R"({"cause": null})", "no \"cause\" and no \"cause_belief\""},
      {R"({"cause": "loose_gravel", "cause_belief": {"loose_gravel": 1}})",
       "give \"cause\" or \"cause_belief\", not both"},
      {R"({"cause": 3})", "\"cause\" must be a cause id or null"},
      {R"({"cause": "loose_gravel", "t": 1.5})", "\"t\" must be an integer"},
      {R"({"cause": "loose_gravel", "episode": "one"})", "\"episode\" must be an integer"},
      {R"({"cause": "loose_gravel", "agent": 10000000000})",
       "\"agent\" = 10000000000 is out of range"},
      {R"({"cause": "loose_gravel", "t": -10000000000})", "\"t\" = -10000000000 is out of range"},
      // Negative values would read as absent (-1 inside an Event) and write back as nothing:
      // found by make fuzz (kept in tests/fuzz/corpus/event_line/negative_t.jsonl).
      {R"({"cause": "low_battery", "t" :-294})", "\"t\" = -294 is out of range (0 to 2147483647)"},
      {R"({"cause": "low_battery", "episode": -1})", "\"episode\" = -1 is out of range"},
      {R"({"cause": "low_battery", "agent": -7})", "\"agent\" = -7 is out of range"},
  };
  for (const Case& c : cases) {
    // The bad line is line 4: two good lines, a blank one, then it.
    const std::string text = good + "\n" + good + "\n\n" + c.line + "\n" + good + "\n";
    const std::string msg = log_error(text, schema, "run/events.jsonl");
    EXPECT_THAT(msg, StartsWith("run/events.jsonl:4: ")) << c.line;
    EXPECT_THAT(msg, HasSubstr(c.expected)) << c.line;
  }
}

TEST(Events, NumbersTooLargeForADoubleAreBadLines) {
  const Schema schema = paper_tables().schema;
  const std::string msg =
      log_error("{\"cause\": \"loose_gravel\", \"confidence\": 1e400}\n", schema);
  EXPECT_THAT(msg, StartsWith("events.jsonl:1: "));
  EXPECT_THAT(msg, HasSubstr("1e400"));
  EventLogOptions skip;
  skip.skip_bad = true;
  const EventLog log = parse_event_log(
      "{\"cause\": \"loose_gravel\", \"confidence\": 1e400}\n{\"cause\": \"loose_gravel\"}\n",
      schema, skip);
  EXPECT_EQ(log.events.size(), 1u);
  EXPECT_EQ(log.bad_lines, 1u);
  EXPECT_EQ(log.bad_by_kind.count("malformed JSON"), 1u);
}

TEST(Events, SkipBadCountsEveryKind) {
  const Schema schema = paper_tables().schema;
  std::string text;
  int line = 0;
  auto add = [&](const std::string& l) {
    text += l + "\n";
    ++line;
  };
  add(R"({"cause": "loose_gravel"})");                                     // good
  add(R"({"cause": )");                                                    // malformed
  add(R"({"cause": "quicksand"})");                                        // unknown id
  add(R"({"cause": "loose_gravel", "effect": "fire"})");                   // unknown id
  add(R"({"cause_belief": {"loose_gravel": 0.5}})");                       // bad belief
  add(R"({"cause": "loose_gravel", "confidence": 2})");                    // bad confidence
  add(R"({"mode": "slip"})");                                              // no cause
  add(R"({"cause": "low_battery", "mode": "stall", "confidence": 0.5})");  // good
  for (int i = 0; i < 10; ++i) add(R"({"cause": "mud"})");                 // unknown id
  text += "\n";
  EventLogOptions options;
  options.skip_bad = true;
  const EventLog log = parse_event_log(text, schema, options, "s.jsonl");
  ASSERT_EQ(log.events.size(), 2u);
  EXPECT_EQ(log.events[0].cause, 1);
  EXPECT_EQ(log.events[1].cause, 5);
  EXPECT_EQ(log.events[1].confidence, 0.5);
  EXPECT_EQ(log.lines_read, static_cast<std::size_t>(line));
  EXPECT_EQ(log.bad_lines, 16u);
  const std::map<std::string, std::size_t> expected = {{"malformed JSON", 1},
                                                       {"unknown id", 12},
                                                       {"bad belief", 1},
                                                       {"bad confidence", 1},
                                                       {"no cause", 1}};
  EXPECT_EQ(log.bad_by_kind, expected);
  ASSERT_EQ(log.first_errors.size(), 10u);
  EXPECT_THAT(log.first_errors[0], StartsWith("s.jsonl:2: malformed JSON"));
  EXPECT_THAT(log.first_errors[1], StartsWith("s.jsonl:3: unknown cause \"quicksand\""));
  EXPECT_THAT(log.first_errors[5], StartsWith("s.jsonl:7: no \"cause\""));
  EXPECT_THAT(log.first_errors[6], StartsWith("s.jsonl:9: unknown cause \"mud\""));
  EXPECT_THAT(log.first_errors[9], StartsWith("s.jsonl:12: "));
}

TEST(Events, BeliefToleranceIsAnOption) {
  const Schema schema = paper_tables().schema;
  const std::string line = R"({"cause_belief": {"loose_gravel": 0.5, "low_battery": 0.4999}})";
  EXPECT_THAT(log_error(line, schema), HasSubstr("cause_belief sums to 0.9999"));
  EventLogOptions loose;
  loose.belief_tolerance = 1e-3;
  EXPECT_EQ(parse_event_log(line, schema, loose).events.size(), 1u);
}

TEST(Events, BeliefToleranceThatIsNoneIsRefusedBeforeReading) {
  const Schema schema = paper_tables().schema;
  const std::string line = R"({"cause_belief": {"loose_gravel": 0.5, "low_battery": 0.5}})";
  const auto path = std::filesystem::path(::testing::TempDir()) / "fmea_events_tolerance.jsonl";
  {
    std::ofstream(path) << line << "\n";
  }
  for (double bad : {std::nan(""), -1.0, 1.0}) {
    EventLogOptions options;
    options.belief_tolerance = bad;
    std::string error;
    EXPECT_FALSE(options.is_valid(&error)) << bad;
    EXPECT_THAT(error, HasSubstr("belief_tolerance = "));
    EXPECT_THROW(parse_event_log(line, schema, options), std::invalid_argument) << bad;
    EXPECT_THROW(load_event_log(path.string(), schema, options), std::invalid_argument) << bad;
    EXPECT_THAT(paper_tables().check(bad), HasSubstr("tol = "));  // Tables::check alike
  }
  std::filesystem::remove(path);
}

TEST(Events, SaveAndLoad) {
  const Tables t = paper_tables();
  const auto dir = std::filesystem::path(::testing::TempDir()) / "fmea_events_test";
  std::filesystem::remove_all(dir);
  const std::string path = (dir / "log.jsonl").string();
  const std::vector<Event> events = assorted_events(t, 3);
  save_event_log(path, t.schema, events);
  const EventLog log = load_event_log(path, t.schema);
  ASSERT_EQ(log.events.size(), events.size());
  for (std::size_t i = 0; i < events.size(); ++i) EXPECT_TRUE(log.events[i] == events[i]);
  // Errors name the file.
  { std::ofstream(path, std::ios::app) << "{\"cause\": \"nope\"}\n"; }
  try {
    load_event_log(path, t.schema);
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), StartsWith(path + ":" + std::to_string(events.size() + 1) + ": "));
  }
  EXPECT_THROW(load_event_log((dir / "missing.jsonl").string(), t.schema), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(Events, SimulationIsSeeded) {
  const Tables t = paper_tables();
  const DiagnosticModel d;
  const auto a = simulate_events(t, 500, 42, d);
  const auto b = simulate_events(t, 500, 42, d);
  const auto c = simulate_events(t, 500, 43, d);
  ASSERT_EQ(a.size(), 500u);
  std::size_t same_as_c = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_TRUE(a[i] == b[i]);
    EXPECT_EQ(a[i].t, static_cast<int>(i));
    EXPECT_GE(a[i].cause, 0);
    EXPECT_EQ(a[i].episode, -1);
    same_as_c += a[i] == c[i];
  }
  EXPECT_LT(same_as_c, 50u);
}

TEST(Events, SimulationRejectsBadModelsAndWeights) {
  const Tables t = paper_tables();
  for (auto set : std::vector<std::function<void(DiagnosticModel&)>>{
           [](DiagnosticModel& d) { d.mode_accuracy = 1.1; },
           [](DiagnosticModel& d) { d.effect_accuracy = -0.1; },
           [](DiagnosticModel& d) { d.correct_confidence_low = 2; },
           [](DiagnosticModel& d) { d.wrong_confidence_high = std::nan(""); },
           [](DiagnosticModel& d) { d.mode_observed = -1; },
           [](DiagnosticModel& d) { d.effect_observed = 1.5; }}) {
    DiagnosticModel d;
    set(d);
    std::string error;
    EXPECT_FALSE(d.is_valid(&error));
    EXPECT_THAT(error, HasSubstr("must be in [0, 1]"));
    EXPECT_THROW(simulate_events(t, 10, 1, d), std::invalid_argument);
  }
  std::string error;
  EXPECT_TRUE(DiagnosticModel().is_valid(&error));
  EXPECT_THROW(simulate_events(t, 10, 1, DiagnosticModel(), Vector::Ones(5)),
               std::invalid_argument);
  struct BadWeights {
    Vector w;
    std::string expected;
  };
  for (const BadWeights& b : {
           BadWeights{Vector::Zero(6), "cause_weights are all 0"},
           BadWeights{(Vector(6) << 1, -1, 1, 1, 1, 1).finished(), "cause_weights[1] = -1"},
           BadWeights{(Vector(6) << 1, 1, std::nan(""), 1, 1, 1).finished(),
                      "cause_weights[2] = nan"},
           BadWeights{(Vector(6) << 1, 1, 1, 1, 1, INFINITY).finished(), "cause_weights[5] = inf"},
       }) {
    try {
      simulate_events(t, 10, 1, DiagnosticModel(), b.w);
      ADD_FAILURE() << "accepted cause weights " << b.w.transpose();
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(b.expected));
    }
  }
}

class EventStatistics : public ::testing::TestWithParam<testing::Shape> {
 protected:
  void SetUp() override { tables_ = testing::shape_tables(GetParam()); }
  // Counts[c][k] of `value(event)` == k among events of cause c.
  template <typename F>
  std::vector<std::vector<double>> counts(const std::vector<Event>& events, int k, F value,
                                          std::vector<double>* per_cause) const {
    std::vector<std::vector<double>> out(tables_.num_causes(), std::vector<double>(k, 0.0));
    per_cause->assign(tables_.num_causes(), 0.0);
    for (const auto& e : events) {
      (*per_cause)[e.cause] += 1;
      const int v = value(e);
      if (v >= 0) out[e.cause][v] += 1;
    }
    return out;
  }
  Tables tables_;
};

TEST_P(EventStatistics, PerfectDiagnosticReportsTheTrueTables) {
  const Tables& t = tables_;
  DiagnosticModel d;
  d.mode_accuracy = 1.0;
  d.effect_accuracy = 1.0;
  const std::size_t n = 30000u * static_cast<std::size_t>(t.num_causes()) / 6u;
  const auto events = simulate_events(t, n, 7, d);
  std::vector<double> per_cause;
  const auto modes = counts(
      events, t.num_modes(), [](const Event& e) { return e.mode; }, &per_cause);
  const auto effects = counts(
      events, t.num_effects(), [](const Event& e) { return e.effect; }, &per_cause);
  const Matrix w_ce = t.w_cm * t.w_me;
  for (int c = 0; c < t.num_causes(); ++c) {
    expect_frequency(per_cause[c], static_cast<double>(n), 1.0 / t.num_causes(), "cause");
    for (int m = 0; m < t.num_modes(); ++m) {
      expect_frequency(modes[c][m], per_cause[c], t.w_cm(c, m), "mode given cause");
    }
    for (int e = 0; e < t.num_effects(); ++e) {
      expect_frequency(effects[c][e], per_cause[c], w_ce(c, e), "effect given cause");
    }
  }
  for (const auto& e : events) {
    EXPECT_GE(e.confidence, d.correct_confidence_low);
    EXPECT_LE(e.confidence, 1.0);
  }
}

TEST_P(EventStatistics, NoisyDiagnosticMixesInUniformReports) {
  const Tables& t = tables_;
  DiagnosticModel d;
  d.mode_accuracy = 0.8;
  d.effect_accuracy = 0.6;
  const std::size_t n = 30000u * static_cast<std::size_t>(t.num_causes()) / 6u;
  const auto events = simulate_events(t, n, 8, d);
  std::vector<double> per_cause;
  const auto modes = counts(
      events, t.num_modes(), [](const Event& e) { return e.mode; }, &per_cause);
  const auto effects = counts(
      events, t.num_effects(), [](const Event& e) { return e.effect; }, &per_cause);
  const Matrix w_ce = t.w_cm * t.w_me;
  for (int c = 0; c < t.num_causes(); ++c) {
    for (int m = 0; m < t.num_modes(); ++m) {
      const double p = d.mode_accuracy * t.w_cm(c, m) + (1 - d.mode_accuracy) / t.num_modes();
      expect_frequency(modes[c][m], per_cause[c], p, "reported mode given cause");
    }
    for (int e = 0; e < t.num_effects(); ++e) {
      const double p = d.effect_accuracy * w_ce(c, e) + (1 - d.effect_accuracy) / t.num_effects();
      expect_frequency(effects[c][e], per_cause[c], p, "reported effect given cause");
    }
  }
}

TEST_P(EventStatistics, CauseWeightsAreFollowed) {
  const Tables& t = tables_;
  Vector w = Vector::LinSpaced(t.num_causes(), 1.0, 3.0);
  w[0] = 0.0;
  const std::size_t n = 40000;
  const auto events = simulate_events(t, n, 5, DiagnosticModel(), w);
  std::vector<double> per_cause(t.num_causes(), 0.0);
  for (const auto& e : events) per_cause[e.cause] += 1;
  EXPECT_EQ(per_cause[0], 0.0);
  for (int c = 0; c < t.num_causes(); ++c) {
    expect_frequency(per_cause[c], static_cast<double>(n), w[c] / w.sum(), "cause weight");
  }
}

TEST_P(EventStatistics, ConfidenceSeparatesRightFromWrongReports) {
  const Tables& t = tables_;
  DiagnosticModel d;
  d.mode_accuracy = 0.7;
  d.effect_accuracy = 0.8;
  d.correct_confidence_low = 0.55;
  d.wrong_confidence_high = 0.4;
  d.mode_observed = 0.75;
  d.effect_observed = 0.5;
  std::mt19937_64 rng(99);
  const int n = 40000;
  double correct = 0, correct_q = 0, wrong_q = 0, mode_seen = 0, effect_seen = 0;
  std::vector<double> true_modes(t.num_modes(), 0.0);
  const int cause = t.num_causes() - 1;
  for (int i = 0; i < n; ++i) {
    const FailureSample s = sample_failure(t, cause, d, rng);
    ASSERT_GE(s.true_mode, 0);
    ASSERT_LT(s.true_mode, t.num_modes());
    ASSERT_GE(s.true_effect, 0);
    ASSERT_LT(s.true_effect, t.num_effects());
    // A true draw is never a structural zero.
    ASSERT_TRUE(t.cm_support(cause, s.true_mode));
    ASSERT_TRUE(t.me_support(s.true_mode, s.true_effect));
    EXPECT_EQ(s.event.cause, cause);
    true_modes[s.true_mode] += 1;
    mode_seen += s.event.mode >= 0;
    effect_seen += s.event.effect >= 0;
    const double q = s.event.confidence;
    // Observed reports that are wrong can only come with low confidence.
    const bool observed_wrong = (s.event.mode >= 0 && s.event.mode != s.true_mode) ||
                                (s.event.effect >= 0 && s.event.effect != s.true_effect);
    if (observed_wrong) {
      EXPECT_LE(q, d.wrong_confidence_high);
    }
    if (q >= d.correct_confidence_low) {
      correct += 1;
      correct_q += q;
    } else {
      ASSERT_LE(q, d.wrong_confidence_high);
      wrong_q += q;
    }
  }
  for (int m = 0; m < t.num_modes(); ++m) {
    expect_frequency(true_modes[m], n, t.w_cm(cause, m), "true mode");
  }
  expect_frequency(mode_seen, n, d.mode_observed, "mode observed");
  expect_frequency(effect_seen, n, d.effect_observed, "effect observed");
  // Both reports right: the mode with probability a_m + (1 - a_m) / |M|, likewise the effect.
  const double p_correct = (d.mode_accuracy + (1 - d.mode_accuracy) / t.num_modes()) *
                           (d.effect_accuracy + (1 - d.effect_accuracy) / t.num_effects());
  expect_frequency(correct, n, p_correct, "both reports right");
  // Uniform confidences: means at the middle of [low, 1] and [0, high] (sd width / sqrt 12).
  const double w1 = 1 - d.correct_confidence_low, w2 = d.wrong_confidence_high;
  EXPECT_NEAR(correct_q / correct, d.correct_confidence_low + w1 / 2,
              5 * w1 / std::sqrt(12.0 * correct));
  EXPECT_NEAR(wrong_q / (n - correct), w2 / 2, 5 * w2 / std::sqrt(12.0 * (n - correct)));
}

INSTANTIATE_TEST_SUITE_P(Shapes, EventStatistics, ::testing::ValuesIn(testing::test_shapes()),
                         [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace fmea::semantics
