#include "fmea/semantics/json_io.hpp"

#include "fmea/semantics/presets.hpp"
#include "test_graphs.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

// Problems of the GraphError `f` throws (a test failure if it throws nothing or something else).
std::vector<std::string> graph_problems(const std::function<void()>& f) {
  try {
    f();
  } catch (const GraphError& e) {
    return e.problems();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected GraphError, got: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected GraphError, nothing was thrown";
  return {};
}

// The one problem parsing `text` as "bad.json" reports; a failure unless there is exactly one,
// and every problem must start with the file name.
std::string parse_problem(const std::string& text) {
  const auto problems = graph_problems([&] { parse_graph(text, "bad.json"); });
  for (const auto& p : problems) EXPECT_THAT(p, StartsWith("bad.json")) << p;
  EXPECT_EQ(problems.size(), 1u) << ::testing::PrintToString(problems);
  return problems.empty() ? "" : problems.front();
}

// A valid document: causes wet, battery; modes slip, stall; effects delay, damage.
struct Doc {
  std::vector<std::string> causes = {R"({"id": "wet", "label": "Wet floor"})",
                                     R"({"id": "battery"})"};
  std::vector<std::string> modes = {R"({"id": "slip"})", R"({"id": "stall", "label": "Stall"})"};
  std::vector<std::string> effects = {R"({"id": "delay", "severity": 0.2})",
                                      R"({"id": "damage", "severity": 1.0, "label": "Damage"})"};
  std::vector<std::string> links = {R"({"from": "wet", "to": "slip", "p": 0.7})",
                                    R"({"from": "wet", "to": "stall", "p": 0.3})",
                                    R"({"from": "battery", "to": "stall", "p": 1.0})",
                                    R"({"from": "slip", "to": "delay", "p": 0.4})",
                                    R"({"from": "slip", "to": "damage", "p": 0.6})",
                                    R"({"from": "stall", "to": "delay", "p": 1.0})"};
  std::string normalize = "false";

  std::string text() const {
    auto list = [](const std::vector<std::string>& items) {
      std::string out = "[";
      for (std::size_t i = 0; i < items.size(); ++i) out += (i ? ",\n    " : "\n    ") + items[i];
      return out + "]";
    };
    return "{\"name\": \"doc\",\n  \"causes\": " + list(causes) + ",\n  \"modes\": " + list(modes) +
           ",\n  \"effects\": " + list(effects) + ",\n  \"links\": " + list(links) +
           ",\n  \"normalize\": " + normalize + "}\n";
  }
};

TEST(JsonIo, ParsesTheDocumentedExample) {
  const std::string text = R"({ "name": "rover",
    "causes":  [{"id": "slippery_terrain", "label": "Slippery terrain"}],
    "modes":   [{"id": "slip"}],
    "effects": [{"id": "delay", "severity": 0.2}],
    "links":   [{"from": "slippery_terrain", "to": "slip", "p": 1.0},
                {"from": "slip", "to": "delay", "p": 1.0}],
    "normalize": false })";
  const FmeaGraph g = parse_graph(text);
  EXPECT_EQ(g.name(), "rover");
  ASSERT_EQ(g.causes().size(), 1u);
  EXPECT_EQ(g.node(g.causes()[0]).id, "slippery_terrain");
  EXPECT_EQ(g.node(g.causes()[0]).label, "Slippery terrain");
  EXPECT_EQ(g.node(g.effects()[0]).severity, 0.2);
  EXPECT_EQ(g.link_p(g.causes()[0], g.modes()[0]), 1.0);
  EXPECT_EQ(g.source(), "<string>");
}

TEST(JsonIo, ParsesTheBaseDocument) {
  const FmeaGraph g = parse_graph(Doc().text(), "doc.json");
  EXPECT_EQ(g.source(), "doc.json");
  EXPECT_EQ(g.causes().size(), 2u);
  EXPECT_EQ(g.modes().size(), 2u);
  EXPECT_EQ(g.effects().size(), 2u);
  EXPECT_EQ(g.num_links(), 6u);
  EXPECT_EQ(g.link_p(*g.find("wet"), *g.find("stall")), 0.3);
  EXPECT_FALSE(g.link_p(*g.find("battery"), *g.find("slip")).has_value());
  EXPECT_EQ(g.node(*g.find("damage")).label, "Damage");
  // Optional parts may be left out: name and normalize.
  EXPECT_NO_THROW(parse_graph(R"({"causes": [{"id": "a"}], "modes": [{"id": "m"}],
      "effects": [{"id": "e", "severity": 0}],
      "links": [{"from": "a", "to": "m", "p": 1}, {"from": "m", "to": "e", "p": 1}]})"));
}

// Malformed JSON: the line is the offending token's line and the column lies within the token.
TEST(JsonIo, MalformedJsonHasLineAndColumn) {
  struct Case {
    std::string text;
    int line, col_first, col_last;
  };
  const std::vector<Case> cases = {
      // Missing comma before "modes" on line 4 (token at columns 3..9).
      {"{\n  \"name\": \"x\",\n  \"causes\": [{\"id\": \"a\"}]\n  \"modes\": []\n}", 4, 3, 9},
      // Trailing comma: the ']' at line 3 column 26.
      {"{\n  \"name\": \"x\",\n  \"causes\": [{\"id\": \"a\"},]\n}", 3, 26, 26},
      // Bad number: "0.5.3" starts at column 8 of line 2, fails at the second '.'.
      {"{\n  \"p\": 0.5.3\n}", 2, 8, 12},
      // Stray character at line 3 column 4.
      {"{\"a\": 1}\n\n   @", 3, 4, 4},
      // Truncated document: the end of input, just past the last character of line 3.
      {"{\n  \"name\": \"x\",\n  \"causes\": [{\"id\": \"a\"}", 3, 24, 25},
      {"", 1, 1, 1},
  };
  for (const Case& c : cases) {
    const std::string msg = parse_problem(c.text);
    // "bad.json:LINE:COL: malformed JSON: ..."
    int line = 0, col = 0;
    ASSERT_EQ(std::sscanf(msg.c_str(), "bad.json:%d:%d: malformed JSON: ", &line, &col), 2) << msg;
    EXPECT_THAT(msg, HasSubstr(": malformed JSON: ")) << msg;
    EXPECT_EQ(line, c.line) << msg;
    EXPECT_GE(col, c.col_first) << msg;
    EXPECT_LE(col, c.col_last) << msg;
  }
}

TEST(JsonIo, NumberTooLargeForADoubleIsAnErrorWithItsPlace) {
  Doc d;
  d.effects[1] = R"({"id": "damage", "severity": 1e400})";
  const std::string msg = parse_problem(d.text());
  EXPECT_THAT(msg, StartsWith("bad.json:"));
  EXPECT_THAT(msg, HasSubstr("1e400"));
  // The literal is on line 10 of the document, from column 34.
  EXPECT_THAT(msg, StartsWith("bad.json:10:34: ")) << msg;
}

TEST(JsonIo, RejectsNonObjectTopLevel) {
  EXPECT_THAT(parse_problem("[1, 2]"), HasSubstr("top level must be an object, got array"));
  EXPECT_THAT(parse_problem("3"), HasSubstr("top level must be an object"));
}

TEST(JsonIo, RejectsUnknownIdsInLinks) {
  Doc d;
  d.links.push_back(R"({"from": "wet", "to": "skid", "p": 0.0})");
  EXPECT_EQ(parse_problem(d.text()), "bad.json: links[6] (wet -> skid): unknown id \"skid\"");
  Doc e;
  e.links[0] = R"({"from": "rain", "to": "slip", "p": 0.7})";
  EXPECT_EQ(parse_problem(e.text()), "bad.json: links[0] (rain -> slip): unknown id \"rain\"");
}

TEST(JsonIo, RejectsDuplicateIds) {
  Doc d;
  d.modes.push_back(R"({"id": "slip"})");
  EXPECT_EQ(parse_problem(d.text()), "bad.json: modes[2]: duplicate id \"slip\"");
  // Ids are unique over all kinds.
  Doc e;
  e.effects.push_back(R"({"id": "wet", "severity": 0.5})");
  EXPECT_EQ(parse_problem(e.text()), "bad.json: effects[2]: duplicate id \"wet\"");
}

TEST(JsonIo, RejectsDuplicateLinks) {
  Doc d;
  d.links.push_back(R"({"from": "wet", "to": "slip", "p": 0.7})");
  EXPECT_EQ(parse_problem(d.text()), "bad.json: links[6] (wet -> slip): duplicate link");
}

TEST(JsonIo, RejectsBadIdSyntax) {
  for (const char* bad : {"Wet", "2wet", "wet-floor", "wet floor", ""}) {
    Doc d;
    d.causes.push_back(std::string(R"({"id": ")") + bad + "\"}");
    const std::string msg = parse_problem(d.text());
    EXPECT_EQ(msg, std::string("bad.json: causes[2]: id \"") + bad +
                       "\" is not valid: expected [a-z][a-z0-9_]*");
  }
}

TEST(JsonIo, RejectsWrongLinkKinds) {
  struct Case {
    const char* link;
    const char* expected;
  };
  for (const Case& c : {
           Case{R"({"from": "wet", "to": "damage", "p": 0.0})",
                "link wet -> damage: a cause cannot lead to a effect"},
           Case{R"({"from": "slip", "to": "stall", "p": 0.0})",
                "link slip -> stall: a mode cannot lead to a mode"},
           Case{R"({"from": "delay", "to": "damage", "p": 0.0})",
                "link delay -> damage: a effect cannot lead to a effect"},
           Case{R"({"from": "damage", "to": "stall", "p": 0.0})",
                "link damage -> stall: a effect cannot lead to a mode"},
       }) {
    Doc d;
    d.links.push_back(c.link);
    const std::string msg = parse_problem(d.text());
    EXPECT_EQ(msg.rfind("bad.json: ", 0), 0u) << msg;
    EXPECT_THAT(msg, HasSubstr(c.expected)) << msg;
  }
}

TEST(JsonIo, RejectsACycleAndNamesIt) {
  Doc d;
  // wet -> slip -> damage -> wet.
  d.links.push_back(R"({"from": "damage", "to": "wet", "p": 0.0})");
  const auto problems = graph_problems([&] { parse_graph(d.text(), "bad.json"); });
  std::string all;
  for (const auto& p : problems) all += p + "\n";
  const bool named = all.find("cycle: wet -> slip -> damage -> wet") != std::string::npos ||
                     all.find("cycle: slip -> damage -> wet -> slip") != std::string::npos ||
                     all.find("cycle: damage -> wet -> slip -> damage") != std::string::npos;
  EXPECT_TRUE(named) << all;
  EXPECT_THAT(all, HasSubstr("bad.json: link damage -> wet: a effect cannot lead to a cause"));
}

TEST(JsonIo, RejectsProbabilitiesOutsideZeroOne) {
  Doc d;
  d.links[0] = R"({"from": "wet", "to": "slip", "p": -0.2})";
  d.links[1] = R"({"from": "wet", "to": "stall", "p": 1.2})";
  const auto problems = graph_problems([&] { parse_graph(d.text(), "bad.json"); });
  std::string all;
  for (const auto& p : problems) all += p + "\n";
  EXPECT_THAT(all,
              HasSubstr("bad.json: link wet -> slip: p = -0.2 is not a probability in [0, 1]"));
  EXPECT_THAT(all,
              HasSubstr("bad.json: link wet -> stall: p = 1.2 is not a probability in [0, 1]"));

  Doc s;
  s.links[2] = R"({"from": "battery", "to": "stall", "p": "1.0"})";
  EXPECT_EQ(parse_problem(s.text()), "bad.json: links[2]: \"p\" must be a number, got string");
}

TEST(JsonIo, RejectsRowSumOffAndPrintsTheSum) {
  Doc d;
  d.links[1] = R"({"from": "wet", "to": "stall", "p": 0.2})";
  EXPECT_THAT(parse_problem(d.text()),
              HasSubstr("bad.json: cause 'wet': outgoing p sum to 0.9, expected 1"));
  Doc m;
  m.links[4] = R"({"from": "slip", "to": "damage", "p": 0.65})";
  EXPECT_THAT(parse_problem(m.text()),
              HasSubstr("bad.json: mode 'slip': outgoing p sum to 1.05, expected 1"));
}

TEST(JsonIo, RejectsCauseOrModeWithoutOutgoingLink) {
  Doc d;
  d.causes.push_back(R"({"id": "idle"})");
  EXPECT_THAT(parse_problem(d.text()), HasSubstr("bad.json: cause 'idle' has no outgoing link"));
  Doc m;
  m.links.pop_back();  // stall -> delay
  EXPECT_THAT(parse_problem(m.text()), HasSubstr("bad.json: mode 'stall' has no outgoing link"));
}

TEST(JsonIo, RejectsBadSeverities) {
  Doc d;
  d.effects[0] = R"({"id": "delay", "severity": -0.1})";
  EXPECT_THAT(parse_problem(d.text()),
              HasSubstr("bad.json: effect 'delay': severity -0.1 must be finite and >= 0"));
  Doc missing;
  missing.effects[0] = R"({"id": "delay"})";
  EXPECT_EQ(parse_problem(missing.text()), "bad.json: effects[0]: missing \"severity\"");
  Doc typed;
  typed.effects[0] = R"({"id": "delay", "severity": null})";
  EXPECT_EQ(parse_problem(typed.text()),
            "bad.json: effects[0]: \"severity\" must be a number, got null");
}

TEST(JsonIo, RejectsEmptyGraph) {
  const std::string msg =
      parse_problem(R"({"name": "void", "causes": [], "modes": [], "effects": [], "links": []})");
  EXPECT_THAT(msg, HasSubstr("bad.json: empty graph"));
}

TEST(JsonIo, RejectsMissingPartsWrongTypesAndUnknownKeys) {
  const auto problems = graph_problems([] {
    parse_graph(R"({"causes": [{"id": "a", "label": 3, "colour": "red"}, 7], "modes": {},
                    "links": [{"from": "a", "to": "m", "p": 1, "q": 2}], "normalize": "yes",
                    "version": 2})",
                "bad.json");
  });
  std::string all;
  for (const auto& p : problems) all += p + "\n";
  EXPECT_THAT(all, HasSubstr("bad.json: top level: unknown key \"version\""));
  EXPECT_THAT(all, HasSubstr("bad.json: causes[0]: unknown key \"colour\""));
  EXPECT_THAT(all, HasSubstr("bad.json: causes[0]: \"label\" must be a string, got number"));
  EXPECT_THAT(all, HasSubstr("bad.json: causes[1]: must be an object, got number"));
  EXPECT_THAT(all, HasSubstr("bad.json: top level: \"modes\" must be a list, got object"));
  EXPECT_THAT(all, HasSubstr("bad.json: top level: missing \"effects\""));
  EXPECT_THAT(all, HasSubstr("bad.json: links[0]: unknown key \"q\""));
  EXPECT_THAT(all, HasSubstr("bad.json: top level: \"normalize\" must be true or false"));
  EXPECT_THAT(all, HasSubstr("bad.json: links[0] (a -> m): unknown id \"m\""));
  EXPECT_EQ(problems.size(), 9u) << all;

  Doc no_links;
  std::string text = no_links.text();
  const auto at = text.find("\"links\"");
  text = text.substr(0, at) + "\"linkz\"" + text.substr(at + 7);
  const auto p2 = graph_problems([&] { parse_graph(text, "bad.json"); });
  std::string all2;
  for (const auto& p : p2) all2 += p + "\n";
  EXPECT_THAT(all2, HasSubstr("missing \"links\""));
  EXPECT_THAT(all2, HasSubstr("unknown key \"linkz\""));

  Doc no_id;
  no_id.modes[0] = R"({"label": "Slip"})";
  const auto p3 = graph_problems([&] { parse_graph(no_id.text(), "bad.json"); });
  ASSERT_FALSE(p3.empty());
  EXPECT_EQ(p3.front(), "bad.json: modes[0]: missing \"id\"");
}

TEST(JsonIo, NormalizeRescalesRows) {
  Doc d;
  d.normalize = "true";
  d.links[0] = R"({"from": "wet", "to": "slip", "p": 3})";
  d.links[1] = R"({"from": "wet", "to": "stall", "p": 1})";
  d.links[3] = R"({"from": "slip", "to": "delay", "p": 0.1})";
  d.links[4] = R"({"from": "slip", "to": "damage", "p": 0.4})";
  const FmeaGraph g = parse_graph(d.text(), "norm.json");
  EXPECT_DOUBLE_EQ(*g.link_p(*g.find("wet"), *g.find("slip")), 0.75);
  EXPECT_DOUBLE_EQ(*g.link_p(*g.find("wet"), *g.find("stall")), 0.25);
  EXPECT_DOUBLE_EQ(*g.link_p(*g.find("slip"), *g.find("delay")), 0.2);
  EXPECT_DOUBLE_EQ(*g.link_p(*g.find("slip"), *g.find("damage")), 0.8);
  EXPECT_EQ(*g.link_p(*g.find("battery"), *g.find("stall")), 1.0);
  EXPECT_NO_THROW(g.validate());
  // Written back, the graph is normalized and says so.
  EXPECT_THAT(graph_to_string(g), HasSubstr("\"normalize\": false"));
  EXPECT_EQ(parse_graph(graph_to_string(g)), g);

  // Without normalize the same document is rejected.
  d.normalize = "false";
  std::string all;
  for (const auto& p : graph_problems([&] { parse_graph(d.text(), "bad.json"); })) all += p + "\n";
  EXPECT_THAT(all, HasSubstr("bad.json: cause 'wet': outgoing p sum to 4, expected 1"));
  EXPECT_THAT(all, HasSubstr("bad.json: mode 'slip': outgoing p sum to 0.5, expected 1"));
  EXPECT_THAT(all, HasSubstr("bad.json: link wet -> slip: p = 3 is not a probability"));
  // Normalizing does not hide a negative p.
  Doc bad;
  bad.normalize = "true";
  bad.links[2] = R"({"from": "battery", "to": "stall", "p": -1})";
  const auto problems = graph_problems([&] { parse_graph(bad.text(), "bad.json"); });
  ASSERT_FALSE(problems.empty());
  EXPECT_EQ(problems[0], "bad.json: link battery -> stall: p = -1 is not a probability in [0, 1]");
}

TEST(JsonIo, LoadGraphNamesTheFile) {
  const auto dir = std::filesystem::path(::testing::TempDir()) / "fmea_json_io_test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "broken.json").string();
  {
    Doc d;
    d.links[1] = R"({"from": "wet", "to": "stall", "p": 0.2})";
    std::ofstream(path) << d.text();
  }
  const auto problems = graph_problems([&] { load_graph(path); });
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_EQ(problems[0].rfind(path + ": cause 'wet': outgoing p sum to 0.9", 0), 0u) << problems[0];

  const std::string missing = (dir / "nope.json").string();
  const auto p2 = graph_problems([&] { load_graph(missing); });
  ASSERT_EQ(p2.size(), 1u);
  EXPECT_THAT(p2[0], HasSubstr(missing));

  std::filesystem::remove_all(dir);
}

TEST(JsonIo, SaveAndLoadGiveTheSameGraph) {
  const auto dir = std::filesystem::path(::testing::TempDir()) / "fmea_json_io_save";
  std::filesystem::remove_all(dir);
  const std::string path = (dir / "sub" / "g.json").string();
  const FmeaGraph g = testing::random_graph(4, 3, 5, 99, 0.3);
  save_graph(g, path);
  const FmeaGraph back = load_graph(path);
  EXPECT_EQ(back, g);
  EXPECT_EQ(back.source(), path);
  EXPECT_EQ(read_file(path), graph_to_string(g));
  // Saving over an existing file replaces it and leaves no temporary file behind.
  save_graph(load_preset("paper-true"), path);
  EXPECT_EQ(load_graph(path), load_preset("paper-true"));
  std::size_t files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir / "sub")) {
    ++files;
    EXPECT_EQ(entry.path().filename(), "g.json");
  }
  EXPECT_EQ(files, 1u);
  EXPECT_THROW(read_file((dir / "missing").string()), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(JsonIo, LoadGraphOrPreset) {
  EXPECT_EQ(load_graph_or_preset("paper-true"), load_preset("paper-true"));
  const auto problems = graph_problems([] { load_graph_or_preset("no-such-thing"); });
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_THAT(problems[0], HasSubstr("no-such-thing"));
  EXPECT_THAT(problems[0], HasSubstr("paper-true"));
  EXPECT_THAT(problems[0], HasSubstr("paper-misspecified"));
}

void expect_round_trip(const FmeaGraph& g) {
  const std::string text = graph_to_string(g);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const FmeaGraph back = parse_graph(text);
  EXPECT_TRUE(back == g) << text;
  EXPECT_EQ(graph_to_string(back), text);
  EXPECT_EQ(graph_to_string(g), text);
  // Exact: every p and severity comes back bit for bit.
  for (std::size_t c = 0; c < g.causes().size(); ++c) {
    for (std::size_t m = 0; m < g.modes().size(); ++m) {
      EXPECT_EQ(g.link_p(g.causes()[c], g.modes()[m]),
                back.link_p(back.causes()[c], back.modes()[m]));
    }
  }
  for (std::size_t e = 0; e < g.effects().size(); ++e) {
    EXPECT_EQ(g.node(g.effects()[e]).severity, back.node(back.effects()[e]).severity);
  }
}

TEST(JsonIo, RoundTripIsExactForPresets) {
  for (const auto& name : preset_names()) {
    SCOPED_TRACE(name);
    expect_round_trip(load_preset(name));
  }
}

TEST(JsonIo, RoundTripIsExactForRandomGraphs) {
  for (const auto& shape : testing::test_shapes()) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      SCOPED_TRACE(shape.name + " seed " + std::to_string(seed));
      expect_round_trip(
          testing::random_graph(shape.causes, shape.modes, shape.effects, seed, 0.35));
    }
  }
}

TEST(JsonIo, RoundTripKeepsAwkwardLabelsAndValues) {
  FmeaGraph g("name with \"quotes\" and \\ backslash");
  auto m = g.mode("m", "Mode \xc3\xa9\xe2\x86\x92 \"quoted\"\n two lines");
  auto e1 = g.effect("e1", 0.1 + 0.2, "tab\there");
  auto e2 = g.effect("e2", 5e-324);
  g.cause("c", "C").leads_to(m, 1.0);
  m.leads_to(e1, 1.0 / 3.0).leads_to(e2, 2.0 / 3.0);
  g.validate();
  expect_round_trip(g);
  const FmeaGraph back = parse_graph(graph_to_string(g));
  EXPECT_EQ(back.node(*back.find("e1")).severity, 0.1 + 0.2);
  EXPECT_EQ(back.node(*back.find("e2")).severity, 5e-324);
  EXPECT_EQ(back.node(*back.find("m")).label, "Mode \xc3\xa9\xe2\x86\x92 \"quoted\"\n two lines");
  EXPECT_EQ(back.name(), "name with \"quotes\" and \\ backslash");
}

TEST(JsonIo, WrittenFormIsTheDocumentedOne) {
  const nlohmann::json j = graph_to_json(parse_graph(Doc().text()));
  EXPECT_EQ(j["name"], "doc");
  EXPECT_EQ(j["causes"][0]["id"], "wet");
  EXPECT_EQ(j["causes"][0]["label"], "Wet floor");
  EXPECT_FALSE(j["causes"][1].contains("label"));
  EXPECT_EQ(j["effects"][1]["severity"], 1.0);
  EXPECT_EQ(j["links"].size(), 6u);
  EXPECT_EQ(j["links"][0]["from"], "wet");
  EXPECT_EQ(j["links"][0]["to"], "slip");
  EXPECT_EQ(j["links"][0]["p"], 0.7);
  EXPECT_EQ(j["normalize"], false);
}

}  // namespace
}  // namespace fmea::semantics

namespace fmea::semantics {
namespace {

TEST(JsonIo, DetectionRatingsOnCauseModeLinksAreReadWrittenAndCompared) {
  Doc doc;
  doc.links[0] = R"({"from": "wet", "to": "slip", "p": 0.7, "detection": 4})";
  const FmeaGraph g = parse_graph(doc.text(), "d.json");
  EXPECT_EQ(g.link_detection(*g.find("wet"), *g.find("slip")), 4);
  EXPECT_EQ(g.link_detection(*g.find("wet"), *g.find("stall")), 0);
  const std::string text = graph_to_string(g);
  EXPECT_THAT(text, HasSubstr("\"detection\": 4"));
  EXPECT_TRUE(parse_graph(text, "again.json") == g);
  // Another rating is another graph.
  FmeaGraph other = g;
  other.set_detection(*other.find("wet"), *other.find("slip"), 5);
  EXPECT_FALSE(other == g);
}

TEST(JsonIo, DetectionRatingsAreCheckedAndNamed) {
  Doc range;
  range.links[0] = R"({"from": "wet", "to": "slip", "p": 0.7, "detection": 11})";
  EXPECT_THAT(parse_problem(range.text()),
              HasSubstr("links[0] (wet -> slip): \"detection\" must be an integer rating 1..10, "
                        "got 11"));
  Doc fraction;
  fraction.links[0] = R"({"from": "wet", "to": "slip", "p": 0.7, "detection": 2.5})";
  EXPECT_THAT(parse_problem(fraction.text()), HasSubstr("must be an integer rating 1..10"));
  Doc on_effect;
  on_effect.links[3] = R"({"from": "slip", "to": "delay", "p": 0.4, "detection": 3})";
  EXPECT_THAT(parse_problem(on_effect.text()),
              HasSubstr("links[3] (slip -> delay): \"detection\" is rated on cause -> mode links "
                        "only"));
}

}  // namespace
}  // namespace fmea::semantics
