#include "fmea/semantics/strict_json.hpp"

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/tables.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace fmea::semantics {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::StartsWith;

// The message parse_json_strict throws for `text` (a failure if it accepts it).
std::string refusal(const std::string& text, const StrictJsonLimits& limits = {}) {
  try {
    parse_json_strict(text, "in.json", limits);
  } catch (const JsonInputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 80);
  return "";
}

// "c" + std::to_string(i), spelled so that GCC 12 does not warn (-Wrestrict, PR 105329).
std::string node_id(const char* prefix, int i) {
  std::string id = prefix;
  id += std::to_string(i);
  return id;
}

std::string nested(std::size_t depth) {
  return std::string(depth, '[') + std::string(depth, ']');
}

TEST(StrictJson, AcceptsWhatThePlainParserAccepts) {
  const std::string text = R"({"a": [1, -2, 3.5, true, null, "x"], "b": {"c": {"d": []}}})";
  EXPECT_EQ(parse_json_strict(text, "in.json"), nlohmann::json::parse(text));
  // The same key in different objects is not a duplicate.
  EXPECT_NO_THROW(parse_json_strict(R"([{"id": 1}, {"id": 2}, {"x": {"id": 3}}])", "in.json"));
}

TEST(StrictJson, RefusesDuplicateKeysNamingKeyAndLine) {
  EXPECT_THAT(refusal("{\n  \"a\": 1,\n  \"a\": 2\n}"),
              StartsWith("in.json:3:5: duplicate key \"a\""));
  // Nested, and after a nested object closed (the inner object's keys do not leak out).
  EXPECT_THAT(refusal(R"({"x": {"k": 1}, "k": 2, "y": {"k": 1, "z": 0, "k": 3}})"),
              HasSubstr("duplicate key \"k\""));
  // A big object (beyond the small linear set) too.
  std::string big = "{";
  for (int i = 0; i < 40; ++i) big.append("\"").append(node_id("k", i)).append("\": 0, ");
  EXPECT_NO_THROW(parse_json_strict(big + "\"last\": 1}", "in.json"));
  EXPECT_THAT(refusal(big + "\"k7\": 1}"), HasSubstr("duplicate key \"k7\""));
}

TEST(StrictJson, RefusesNulBytesWherePlainParsingWouldStop) {
  const std::string text = std::string("{\"a\": 1}") + '\0' + "garbage";
  EXPECT_THAT(refusal(text), StartsWith("in.json:1:9: NUL byte"));
  EXPECT_THAT(refusal(std::string("[\"a") + '\0' + "b\"]"), HasSubstr("NUL byte"));
}

TEST(StrictJson, RefusesNestingBeyondTheLimitWithoutRecursing) {
  EXPECT_NO_THROW(parse_json_strict(nested(64), "in.json"));
  EXPECT_THAT(refusal(nested(65)), StartsWith("in.json:1:65: nested deeper than 64"));
  // 100k levels: refused at level 65, no stack overflow.
  EXPECT_THAT(refusal(nested(100000)), HasSubstr("nested deeper than 64"));
  std::string objects;
  for (int i = 0; i < 100000; ++i) objects += "{\"a\": ";
  EXPECT_THAT(refusal(objects), HasSubstr("nested deeper than 64"));
  StrictJsonLimits shallow;
  shallow.max_depth = 2;
  EXPECT_THAT(refusal(R"({"a": {"b": {}}})", shallow), HasSubstr("nested deeper than 2"));
}

TEST(StrictJson, RefusesOversizedTextAndHugeNumbers) {
  StrictJsonLimits small;
  small.max_bytes = 10;
  EXPECT_THAT(refusal(R"({"abc": 12345})", small), HasSubstr("more than the limit of 10"));
  EXPECT_THAT(refusal("{\n\"p\": 1e400}"), StartsWith("in.json:2:"));
  EXPECT_THAT(refusal("{\n\"p\": 1e400}"), HasSubstr("1e400"));
  EXPECT_THAT(refusal("{\"a\": }"), StartsWith("in.json:1:7: malformed JSON"));
}

TEST(StrictJson, IntegersAreRangeCheckedNotWrapped) {
  using nlohmann::json;
  EXPECT_EQ(json_int_in(json::parse("4294967298"), INT32_MIN, INT32_MAX), std::nullopt);
  EXPECT_EQ(json_int_in(json::parse("-1"), 0, 10), std::nullopt);
  EXPECT_EQ(json_int_in(json::parse("18446744073709551615"), 0, INT64_MAX), std::nullopt);
  EXPECT_EQ(json_int_in(json::parse("2.0"), 0, 10), std::nullopt);
  EXPECT_EQ(json_int_in(json::parse("\"3\""), 0, 10), std::nullopt);
  EXPECT_EQ(json_int_in(json::parse("-7"), -10, 10), -7);
  EXPECT_EQ(json_int_in(json::parse("7"), -10, 10), 7);
  EXPECT_EQ(json_uint64(json::parse("-1")), std::nullopt);
  EXPECT_EQ(json_uint64(json::parse("18446744073709551615")), UINT64_MAX);
  EXPECT_EQ(json_uint64(json::parse("1e3")), std::nullopt);
}

TEST(StrictJson, DescribeDoesNotPrintContainers) {
  using nlohmann::json;
  EXPECT_EQ(describe_json(json::parse("[1, [2, [3]]]")), "an array of 2 entries");
  EXPECT_EQ(describe_json(json::parse(R"({"a": {"b": 1}})")), "an object with 1 key");
  EXPECT_EQ(describe_json(json::parse("12")), "12");
  EXPECT_EQ(describe_json(json(std::string(100, 'x'))), "\"" + std::string(40, 'x') + "\"...");
}

TEST(StrictJson, FiniteDoubleTakesTheWholeText) {
  EXPECT_EQ(parse_finite_double("0.25"), 0.25);
  EXPECT_EQ(parse_finite_double("-3e2"), -300.0);
  for (const char* bad : {"1abc", "nan", "inf", "-inf", "", " 1", "1 ", "1e400", "0x10"}) {
    EXPECT_EQ(parse_finite_double(bad), std::nullopt) << bad;
  }
}

class InputFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fmea_strict_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(InputFiles, ReadRefusesNonRegularAndOversizedFiles) {
  EXPECT_THAT([&] { read_input_file("/dev/zero"); },
              ::testing::ThrowsMessage<JsonInputError>(HasSubstr("is a character device")));
  EXPECT_THAT([&] { read_input_file(dir_.string()); },
              ::testing::ThrowsMessage<JsonInputError>(HasSubstr("is a directory")));
  EXPECT_THAT([&] { read_input_file(path("missing.json")); },
              ::testing::ThrowsMessage<JsonInputError>(HasSubstr("No such file")));
  std::ofstream(path("big.json")) << std::string(100, ' ');
  EXPECT_THAT([&] { read_input_file(path("big.json"), 99); },
              ::testing::ThrowsMessage<JsonInputError>(HasSubstr("100 bytes, more than the limit")));
  EXPECT_EQ(read_input_file(path("big.json"), 100).size(), 100u);
  // A FIFO without a writer is refused at once: opening it must not wait for one (issue 30).
  ASSERT_EQ(::mkfifo(path("pipe.json").c_str(), 0600), 0);
  EXPECT_THAT([&] { read_input_file(path("pipe.json")); },
              ::testing::ThrowsMessage<JsonInputError>(HasSubstr("pipe.json: is a FIFO")));
  EXPECT_THROW(load_graph(path("pipe.json")), GraphError);
  EXPECT_THAT([&] { load_event_log(path("pipe.json"),
                                   tables_from_graph(load_preset("paper-true")).schema); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("is a FIFO")));
  // The graph and event readers go through the same checks.
  EXPECT_THROW(load_graph("/dev/zero"), GraphError);
  EXPECT_THAT([&] { load_event_log("/dev/zero", tables_from_graph(load_preset("paper-true")).schema); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("character device")));
}

TEST_F(InputFiles, AtomicWriteKeepsModeRefusesFoldersAndGivesErrno) {
  const std::string file = path("out.json");
  write_file_atomic(file, "one");
  ::chmod(file.c_str(), 0640);
  write_file_atomic(file, "two");
  struct stat st {};
  ASSERT_EQ(::stat(file.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
  EXPECT_EQ(read_file(file), "two");

  std::filesystem::create_directories(path("folder"));
  EXPECT_THAT([&] { write_file_atomic(path("folder"), "x"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("is a directory")));
  EXPECT_TRUE(std::filesystem::is_directory(path("folder")));
  // A parent that is a file: the message carries the system's reason, not "Success".
  EXPECT_THAT([&] { write_file_atomic(path("out.json") + "/x", "x"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("Not a directory")));
  EXPECT_EQ(read_file(file), "two");
}

TEST_F(InputFiles, AppendAddsToTheEndAndGivesErrno) {
  const std::string file = path("log.csv");
  append_to_file(file, "a,b\n");
  append_to_file(file, "1,2\n");
  EXPECT_EQ(read_file(file), "a,b\n1,2\n");
  std::filesystem::create_directories(path("folder"));
  EXPECT_THAT([&] { append_to_file(path("folder"), "x"); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  AllOf(HasSubstr(path("folder")), HasSubstr("Is a directory"))));
  EXPECT_THAT([&] { append_to_file(file + "/x", "x"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("Not a directory")));
  EXPECT_EQ(read_file(file), "a,b\n1,2\n");
}

TEST(StrictJsonGraphs, GraphReaderRefusesDuplicateKeysAndDepth) {
  const std::string text = graph_to_string(load_preset("paper-true"));
  // A second "name" key at the top.
  const std::string dup = "{\"name\": \"x\"," + text.substr(1);
  try {
    parse_graph(dup, "g.json");
    FAIL() << "accepted a duplicate key";
  } catch (const GraphError& e) {
    EXPECT_THAT(e.what(), StartsWith("g.json:"));
    EXPECT_THAT(e.what(), HasSubstr("duplicate key \"name\""));
  }
  EXPECT_THROW(parse_graph("{\"name\": " + nested(100000) + "}", "g.json"), GraphError);
}

TEST(StrictJsonGraphs, EventLinesRefuseDuplicateKeysAndNul) {
  const Schema s = tables_from_graph(load_preset("paper-true")).schema;
  const std::string cause = s.cause_ids[0];
  const std::string good = "{\"cause\": \"" + cause + "\", \"mode\": null, \"effect\": null}";
  EXPECT_EQ(parse_event_log(good + "\n", s).events.size(), 1u);
  // Known key repeated (the fast scanner hands it to the full parser).
  EXPECT_THAT([&] { parse_event_log(good + "\n{\"cause\": \"" + cause + "\", \"cause\": \"" +
                                        cause + "\"}\n", s, {}, "log.jsonl"); },
              ::testing::ThrowsMessage<std::runtime_error>(
                  StartsWith("log.jsonl:2: duplicate key \"cause\"")));
  // Unknown key repeated.
  EXPECT_THAT([&] { parse_event_log("{\"cause\": \"" + cause + "\", \"x\": 1, \"x\": 2}\n", s,
                                    {}, "log.jsonl"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("duplicate key \"x\"")));
  // A NUL byte ends nothing: the line is refused.
  EXPECT_THAT([&] { parse_event_log(good + '\0' + "junk\n", s, {}, "log.jsonl"); },
              ::testing::ThrowsMessage<std::runtime_error>(HasSubstr("NUL byte")));
  // With skip_bad they are counted by kind.
  EventLogOptions skip;
  skip.skip_bad = true;
  const EventLog log =
      parse_event_log(good + "\n{\"cause\": \"" + cause + "\", \"t\": 1, \"t\": 2}\n", s, skip);
  EXPECT_EQ(log.events.size(), 1u);
  EXPECT_EQ(log.bad_by_kind.at("duplicate key"), 1u);
}

// A graph of n causes, 10 modes, 5 effects, two links per cause.
FmeaGraph wide_graph(int n) {
  FmeaGraph g("wide");
  std::vector<NodeRef> modes, effects;
  for (int e = 0; e < 5; ++e) effects.push_back(g.effect(node_id("e", e), 0.1 * e));
  for (int m = 0; m < 10; ++m) {
    modes.push_back(g.mode(node_id("m", m)));
    modes.back().leads_to(effects[m % 5], 1.0);
  }
  for (int c = 0; c < n; ++c) {
    g.cause(node_id("c", c)).leads_to(modes[c % 10], 0.5).leads_to(modes[(c + 1) % 10], 0.5);
  }
  return g;
}

TEST(StrictJson, StreamedArraysHandOverElementsInOrder) {
  std::vector<std::string> seen;
  StreamedArrays streamed;
  streamed.keys = {"list"};
  streamed.on_element = [&](const std::string& key, std::size_t i, nlohmann::json&& e) {
    seen.push_back(key + std::to_string(i) + "=" + e.dump());
  };
  streamed.on_array_end = [&](const std::string& key) { seen.push_back("end " + key); };
  const nlohmann::json doc = parse_json_strict(
      R"({"a": [1, {"list": [9]}], "list": [{"x": [1, {"y": 2}]}, 3, [4, [5]], "s"], "b": 2})",
      "in.json", streamed);
  EXPECT_EQ(doc, nlohmann::json::parse(R"({"a": [1, {"list": [9]}], "list": [], "b": 2})"));
  EXPECT_EQ(seen, (std::vector<std::string>{"list0={\"x\":[1,{\"y\":2}]}", "list1=3",
                                            "list2=[4,[5]]", "list3=\"s\"", "end list"}));
  // The checks still apply inside streamed elements.
  EXPECT_THROW(parse_json_strict(R"({"list": [{"k": 1, "k": 2}]})", "in.json", streamed),
               JsonInputError);
  EXPECT_THROW(parse_json_strict("{\"list\": [" + nested(64) + "]}", "in.json", streamed),
               JsonInputError);
}

TEST(StrictJsonGraphs, ListsInAnyOrderGiveTheSameGraph) {
  const FmeaGraph g = load_preset("paper-true");
  nlohmann::json doc = graph_to_json(g);
  // links first, then effects, modes, causes: read as if in the usual order.
  std::string text = "{\"links\": " + doc["links"].dump() + ", \"effects\": " +
                     doc["effects"].dump() + ", \"name\": " + doc["name"].dump() +
                     ", \"modes\": " + doc["modes"].dump() + ", \"causes\": " +
                     doc["causes"].dump() + "}";
  EXPECT_EQ(parse_graph(text), g);
  // A problem in each list is reported list by list, top level first.
  const std::string bad = R"({"links": [{"from": "c", "to": "zz", "p": 1}], "modes": [{"id": "m"}],
      "causes": [{"id": "c", "colour": 1}], "effects": [{"id": "e", "severity": 1}], "x": 1})";
  try {
    parse_graph(bad, "b.json");
    FAIL() << "accepted";
  } catch (const GraphError& e) {
    ASSERT_EQ(e.problems().size(), 3u) << e.what();
    EXPECT_THAT(e.problems()[0], HasSubstr("top level: unknown key \"x\""));
    EXPECT_THAT(e.problems()[1], HasSubstr("causes[0]: unknown key \"colour\""));
    EXPECT_THAT(e.problems()[2], HasSubstr("links[0] (c -> zz): unknown id \"zz\""));
  }
}

TEST(StrictJsonGraphs, FindIsByIdAndTablesMatchTheGraph) {
  const FmeaGraph g = wide_graph(2000);
  for (int c : {0, 1, 999, 1999}) {
    const auto v = g.find(node_id("c", c));
    ASSERT_TRUE(v.has_value());
    EXPECT_EQ(g.node(*v).id, node_id("c", c));
  }
  EXPECT_FALSE(g.find("c2000").has_value());
  EXPECT_FALSE(g.find("").has_value());
  const Tables t = tables_from_graph(g);
  EXPECT_EQ(t.w_cm(1999, 9), 0.5);
  EXPECT_EQ(t.w_cm(1999, 0), 0.5);
  EXPECT_EQ(t.w_cm(1999, 1), 0.0);
  EXPECT_FALSE(t.cm_support(1999, 1));
  EXPECT_EQ(t.w_me(7, 2), 1.0);
  // Writing then reading gives the same graph (links in table order).
  EXPECT_EQ(parse_graph(graph_to_string(g)), g);
}

TEST(StrictJsonGraphs, DenseTablesOfAHugeSparseGraphAreRefusedWithTheSize) {
  // 9000 x 9000 x 9000 with one link per row: 1.6e8 dense entries.
  FmeaGraph g("sparse");
  const int n = 9000;
  std::vector<NodeRef> modes, effects;
  for (int i = 0; i < n; ++i) effects.push_back(g.effect(node_id("e", i), 1.0));
  for (int i = 0; i < n; ++i) {
    modes.push_back(g.mode(node_id("m", i)));
    modes.back().leads_to(effects[i], 1.0);
  }
  for (int i = 0; i < n; ++i) g.cause(node_id("c", i)).leads_to(modes[i], 1.0);
  EXPECT_NO_THROW(g.validate());
  EXPECT_THAT([&] { tables_from_graph(g); },
              ::testing::ThrowsMessage<GraphError>(HasSubstr("GiB, more than the limit")));
}

TEST(StrictJsonGraphs, DotEscapesLabels) {
  FmeaGraph g("n\"ame");
  auto m = g.mode("m", "x\"]; evil [label=\"y");
  auto e = g.effect("e", 1.0, "back\\slash\nline");
  g.cause("c", "c").leads_to(m, 1.0);
  m.leads_to(e, 1.0);
  const std::string dot = g.to_dot();
  EXPECT_THAT(dot, HasSubstr("label=\"x\\\"]; evil [label=\\\"y\""));
  EXPECT_THAT(dot, HasSubstr("back\\\\slash\\nline"));
  EXPECT_THAT(dot, HasSubstr("label=\"n\\\"ame\""));
  // Every quote that is not escaped opens or closes a string: an even number per line.
  std::istringstream lines(dot);
  for (std::string line; std::getline(lines, line);) {
    int quotes = 0;
    for (std::size_t i = 0; i < line.size(); ++i) {
      if (line[i] == '\\') {
        ++i;
      } else if (line[i] == '"') {
        ++quotes;
      }
    }
    EXPECT_EQ(quotes % 2, 0) << line;
  }
}

}  // namespace
}  // namespace fmea::semantics
