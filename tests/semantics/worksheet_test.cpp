#include "fmea/semantics/worksheet.hpp"

#include "fmea/semantics/csv.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/presets.hpp"
#include "test_graphs.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <regex>
#include <string>

namespace fmea::semantics {
namespace {

using ::testing::HasSubstr;
using testing::Shape;

// The graph as JSON with nodes and links sorted by id: equal for graphs that hold the same model
// whatever the order of their nodes.
nlohmann::json canonical(const FmeaGraph& g) {
  nlohmann::json j = graph_to_json(g);
  for (const char* list : {"causes", "modes", "effects"}) {
    std::sort(j[list].begin(), j[list].end(),
              [](const auto& a, const auto& b) { return a["id"] < b["id"]; });
  }
  std::sort(j["links"].begin(), j["links"].end(), [](const auto& a, const auto& b) {
    return std::make_pair(a["from"], a["to"]) < std::make_pair(b["from"], b["to"]);
  });
  return j;
}

// Every cause -> mode link of `g` gets a detection rating (some left unrated).
void rate_detection(FmeaGraph* g, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> d(0, 10);
  for (Vertex c : g->causes()) {
    for (Vertex m : g->modes()) {
      if (g->link_p(c, m)) g->set_detection(c, m, d(rng));
    }
  }
}

std::string problems_of(const std::string& csv) {
  try {
    parse_worksheet(csv, "ws.csv", default_rating_scales());
  } catch (const GraphError& e) {
    return e.what();
  }
  ADD_FAILURE() << "the worksheet was accepted:\n" << csv;
  return "";
}

constexpr const char* kHeader =
    "Item,Failure mode,Effect,S,Cause,O,D\n";

TEST(RatingScales, DefaultScalesGiveEachLevelItsOwnRating) {
  const RatingScales& s = default_rating_scales();
  for (int r = 1; r <= 10; ++r) {
    EXPECT_EQ(s.severity_rating(s.severity[r - 1].value), r);
    EXPECT_EQ(s.occurrence_rating(s.occurrence[r - 1].value), r);
  }
  EXPECT_EQ(s.severity_rating(-1.0), 1);
  EXPECT_EQ(s.severity_rating(7.0), 10);
  EXPECT_EQ(s.occurrence_rating(1.0), 10);
  // Occurrence bins are geometric: 0.03 is nearer 0.02 than 0.05 on a log scale (sqrt(0.001)).
  EXPECT_EQ(s.occurrence_rating(0.031), 3);
  EXPECT_EQ(s.occurrence_rating(0.032), 4);
  // The action priority table of the AIAG-VDA handbook at a few corners.
  EXPECT_EQ(s.priority(10, 10, 10), 'H');
  EXPECT_EQ(s.priority(1, 10, 10), 'L');
  EXPECT_EQ(s.priority(9, 4, 1), 'M');
  EXPECT_EQ(s.priority(5, 8, 6), 'H');
  EXPECT_EQ(s.priority(5, 5, 5), 'L');
  EXPECT_EQ(s.priority(10, 1, 10), 'L');
  EXPECT_THROW(s.priority(0, 1, 1), std::invalid_argument);
}

TEST(RatingScales, AFileWithProblemsNamesEachOne) {
  const char* root = std::getenv("FMEA_SOURCE_DIR");
  ASSERT_NE(root, nullptr) << "FMEA_SOURCE_DIR is not set (ctest sets it)";
  nlohmann::json doc =
      nlohmann::json::parse(read_file(std::string(root) + "/semantics/scales/default.json"));
  // The shipped file is the compiled-in default.
  const RatingScales shipped = parse_rating_scales(doc.dump(), "default.json");
  EXPECT_EQ(shipped.action_priority, default_rating_scales().action_priority);
  doc["severity"].erase(doc["severity"].begin() + 3);       // no rating 4
  doc["occurrence"][5]["p"] = 0.01;                          // not increasing
  doc["action_priority"].erase(doc["action_priority"].end() - 1);  // no catch-all rule
  try {
    parse_rating_scales(doc.dump(), "my-scales.json");
    FAIL() << "accepted";
  } catch (const GraphError& e) {
    const std::string what = e.what();
    EXPECT_THAT(what, HasSubstr("my-scales.json: severity: no level for rating 4"));
    EXPECT_THAT(what, HasSubstr("my-scales.json: occurrence: values must increase with the rating"));
    EXPECT_THAT(what, HasSubstr("my-scales.json: action_priority: no rule covers S 1, O 1, D 1"));
  }
}

TEST(Worksheet, AHandWrittenSheetBecomesTheGraphItSays) {
  const std::string csv = std::string(kHeader) +
                          "Pump,Seal leak,Fluid loss,7,Worn seal,8,4\n"
                          "Pump,Seal leak,Motor trip,9,Worn seal,8,4\n"
                          "Pump,Bearing seizure,Motor trip,9,Worn seal,5,6\n"
                          "Pump,Bearing seizure,Motor trip,9,Dry running,9,3\n";
  std::vector<std::string> notes;
  const FmeaGraph g = parse_worksheet(csv, "pump.csv", default_rating_scales(), "", &notes);
  EXPECT_EQ(g.name(), "Pump");
  const Tables t = tables_from_graph(g);
  ASSERT_EQ(t.schema.cause_ids, (std::vector<std::string>{"worn_seal", "dry_running"}));
  ASSERT_EQ(t.schema.mode_ids, (std::vector<std::string>{"seal_leak", "bearing_seizure"}));
  ASSERT_EQ(t.schema.effect_ids, (std::vector<std::string>{"fluid_loss", "motor_trip"}));
  EXPECT_EQ(t.schema.cause_labels[0], "Worn seal");
  // O 8 -> 0.5 and O 5 -> 0.1 on the default scale, normalized over the cause's modes.
  EXPECT_NEAR(t.w_cm(0, 0), 0.5 / 0.6, 1e-12);
  EXPECT_NEAR(t.w_cm(0, 1), 0.1 / 0.6, 1e-12);
  EXPECT_EQ(t.w_cm(1, 1), 1.0);
  EXPECT_FALSE(t.cm_support(1, 0));
  // P(effect | mode) not given: split evenly, and said so.
  EXPECT_EQ(t.w_me(0, 0), 0.5);
  EXPECT_EQ(t.w_me(1, 1), 1.0);
  ASSERT_EQ(notes.size(), 1u);
  EXPECT_THAT(notes[0], HasSubstr("seal_leak"));
  // S 7 and 9 on the default severity scale.
  EXPECT_NEAR(t.severity[0], 0.667, 1e-12);
  EXPECT_NEAR(t.severity[1], 0.889, 1e-12);
  EXPECT_EQ(g.link_detection(*g.find("dry_running"), *g.find("bearing_seizure")), 3);
  // The ranking: RPN = S x O x D with O recomputed from the normalized probability.
  const auto rows = rank_worksheet(worksheet_rows(g, default_rating_scales()));
  ASSERT_EQ(rows.size(), 4u);
  for (const auto& r : rows) EXPECT_EQ(r.rpn, r.s * r.o * r.d);
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_GE(rows[i - 1].rpn, rows[i].rpn);
}

class WorksheetRoundTrip : public ::testing::TestWithParam<Shape> {};

TEST_P(WorksheetRoundTrip, ExportThenImportGivesTheGraphBack) {
  const Shape& shape = GetParam();
  FmeaGraph g = shape.name == "paper_6x5x4"
                    ? load_preset("paper-true")
                    : testing::random_graph(shape.causes, shape.modes, shape.effects, 17,
                                            shape.causes >= 30 ? 0.4 : 0.0);
  rate_detection(&g, 3);
  const RatingScales& scales = default_rating_scales();
  const std::string csv = worksheet_csv(g, scales);
  const FmeaGraph back = parse_worksheet(csv, "rt.csv", scales);
  EXPECT_EQ(canonical(back), canonical(g));
  // Export of the imported graph gives the same rows (in another order where nodes first appear
  // out of their graph order): nothing drifts on a second trip.
  auto sorted_lines = [](const std::string& text) {
    std::vector<std::string> lines;
    std::size_t start = 0;
    for (std::size_t end; (end = text.find('\n', start)) != std::string::npos; start = end + 1) {
      lines.push_back(text.substr(start, end - start));
    }
    std::sort(lines.begin(), lines.end());
    return lines;
  };
  EXPECT_TRUE(sorted_lines(worksheet_csv(back, scales)) == sorted_lines(csv));
  // Where every node first appears in graph order, the order comes back too.
  if (GetParam().name == "paper_6x5x4") {
    EXPECT_TRUE(back == g);
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, WorksheetRoundTrip, ::testing::ValuesIn(testing::test_shapes()),
                         [](const auto& info) { return info.param.name; });

TEST(Worksheet, OrphanModesAndEffectsSurviveTheRoundTrip) {
  FmeaGraph g("orphans");
  auto m = g.mode("m_used"), lone = g.mode("m_lone");
  auto e = g.effect("e_used", 0.5), e_lone = g.effect("e_lone", 0.2, "Lonely effect");
  g.cause("c").leads_to(m, 1.0);
  m.leads_to(e, 1.0);
  lone.leads_to(e, 1.0);
  (void)e_lone;
  g.validate();
  const std::string csv = worksheet_csv(g, default_rating_scales());
  EXPECT_TRUE(parse_worksheet(csv, "o.csv", default_rating_scales()) == g) << csv;
}

// Labels and ids that a spreadsheet would run as formulas (issue 30): written inert in both the
// worksheet and the calibrated worksheet, read back as the same graph.
TEST(Worksheet, FormulaLikeLabelsAreWrittenInertAndImportAsThemselves) {
  FmeaGraph g("=HYPERLINK(\"http://x\",\"y\")");
  auto m = g.mode("m1", "=cmd|' /C calc'!A0");
  auto e = g.effect("e1", 0.5, "@SUM(A1:A9)");
  g.cause("c1", "+1+cmd|' /C calc'!A0").leads_to(m, 1.0);
  g.cause("c2", "-2+3").leads_to(m, 1.0);
  m.leads_to(e, 1.0);
  g.validate();
  const RatingScales& scales = default_rating_scales();
  const Tables t = tables_from_graph(g);
  for (const std::string& csv : {worksheet_csv(g, scales),
                                 calibrated_worksheet_csv(g, t, nullptr, scales)}) {
    // No cell of the text (at a line start or after a comma, quoted or not) starts a formula
    // (a CR that ends a record is no cell).
    const std::regex formula_cell(R"re((^|[,\n])"?([=+@\t]|\r(?!\n)|-[^0-9.]))re");
    EXPECT_FALSE(std::regex_search(csv, formula_cell)) << csv;
    EXPECT_EQ(canonical(parse_worksheet(csv, "f.csv", scales)), canonical(g)) << csv;
  }
}

TEST(Worksheet, EveryProblemNamesItsRowAndColumn) {
  const std::string what = problems_of(std::string(kHeader) +
                                       "Pump,Seal leak,Fluid loss,7,Worn seal,11,4\n"
                                       "Pump,Seal leak,Motor trip,,Worn seal,8,4\n"
                                       "Pump,Seal leak,Noise,3,Worn seal,7,4\n"
                                       "Pump,Seal leak,Noise,4,Dry running,2,x\n");
  EXPECT_THAT(what, HasSubstr("ws.csv: row 2 (line 2), column 6 (occurrence): \"11\" is not a "
                              "rating (an integer 1..10)"));
  EXPECT_THAT(what, HasSubstr("ws.csv: row 3 (line 3), column 4 (severity): missing severity S"));
  EXPECT_THAT(what, HasSubstr("row 4 (line 4), column 6 (occurrence): the occurrence of "
                              "(worn_seal -> seal_leak) differs from the one on row 3"));
  EXPECT_THAT(what, HasSubstr("row 5 (line 5), column 4 (severity): effect \"noise\" has "
                              "severity 0.333 here and 0.222 on row 4"));
  EXPECT_THAT(what, HasSubstr("row 5 (line 5), column 7 (detection): \"x\" is not a rating"));
}

TEST(Worksheet, ACauseWhoseOccurrencesCannotBeNormalizedIsNamed) {
  const std::string what = problems_of(std::string(kHeader) +
                                       "Pump,Seal leak,Fluid loss,7,Worn seal,1,4\n"
                                       "Pump,Bearing seizure,Fluid loss,7,Worn seal,1,4\n");
  EXPECT_THAT(what, HasSubstr("row 2 (line 2), column 6 (occurrence): cause \"worn_seal\": its "
                              "occurrences cannot be normalized"));
  EXPECT_THAT(what, HasSubstr("(rows 2, 3)"));
}

// The same problem on many rows is one message with the rows, their count and their lines (a
// sheet one column short used to print one identical line per row).
TEST(Worksheet, AProblemRepeatedOnManyRowsIsReportedOnce) {
  std::string sheet = kHeader;
  for (int i = 0; i < 14; ++i) {
    sheet += "Pump,Seal leak " + std::to_string(i) + ",Fluid loss,7,Worn seal,8\n";
  }
  sheet += "Pump,Bearing,Fluid loss,7,Worn seal,8,4\n";      // row 16: whole
  sheet += "Pump,Bearing 2,Fluid loss,7,Worn seal,8\n";      // row 17: short again
  sheet += "Pump,Bearing 3,Fluid loss,7,Worn seal,8,4,1\n";  // row 18: one field too many
  try {
    parse_worksheet(sheet, "ws.csv", default_rating_scales());
    FAIL() << "expected a GraphError";
  } catch (const GraphError& e) {
    ASSERT_EQ(e.problems().size(), 2u);
    EXPECT_EQ(e.problems()[0],
              "ws.csv: rows 2-15, 17 (15 rows; lines 2-15, 17): 6 fields, the header has 7");
    EXPECT_EQ(e.problems()[1], "ws.csv: row 18 (line 18): 8 fields, the header has 7");
  }
  // A cell problem repeated down a column names the column once.
  std::string ratings = kHeader;
  for (int i = 0; i < 3; ++i) {
    ratings += "Pump,Leak " + std::to_string(i) + ",Fluid loss,7,Worn seal,8,x\n";
  }
  EXPECT_THAT(problems_of(ratings), HasSubstr("ws.csv: rows 2-4 (3 rows; lines 2-4), column 7 "
                                              "(detection): \"x\" is not a rating"));
}

TEST(Worksheet, UnknownColumnsGetTheKnownNamesAndAGuess) {
  const std::string what = problems_of("Item,Failure mode,Effect,Severty,Cause,O,D\n");
  EXPECT_THAT(what, HasSubstr("column 4: unknown column \"Severty\" (did you mean \"severity\"?); "
                              "known: item (or item_function, item/function, function), cause,"));
  EXPECT_THAT(what, HasSubstr("failure_mode (or mode)"));
  EXPECT_THAT(what, HasSubstr("severity (or S)"));
  EXPECT_THAT(what, HasSubstr("occurrence (or O)"));
  EXPECT_THAT(what, HasSubstr("detection (or D)"));
  EXPECT_THAT(what, HasSubstr("action_priority (or AP)"));
  // No guess where nothing is near: "SEV" is 3 edits from "rpn" and 5 from "severity".
  EXPECT_THAT(problems_of("Item,Failure mode,Effect,SEV,Cause,O,D\n"),
              ::testing::AllOf(HasSubstr("unknown column \"SEV\"; known: item"),
                               ::testing::Not(HasSubstr("did you mean"))));
}

TEST(Worksheet, HeaderAndShapeProblems) {
  EXPECT_THAT(problems_of("Item,Failure mode,Effect,S,Cause,Occurrense\n"),
              HasSubstr("ws.csv: row 1 (line 1), column 6: unknown column \"Occurrense\""));
  EXPECT_THAT(problems_of("Failure mode,Effect,Cause,O\n"),
              HasSubstr("no column for the severity"));
  EXPECT_THAT(problems_of(std::string(kHeader) + "Pump,Seal leak,Fluid loss,7,Worn seal,8,4,9\n"),
              HasSubstr("row 2 (line 2): 8 fields, the header has 7"));
  // A row cut short is refused too (it was read with its last cells empty).
  EXPECT_THAT(problems_of(std::string(kHeader) + "Pump,Seal leak,Fluid loss,7,Worn seal,8\n"),
              HasSubstr("row 2 (line 2): 6 fields, the header has 7"));
  EXPECT_THAT(problems_of(std::string(kHeader) + "Pump,Seal leak,Fluid loss,7,Worn seal,8,4\n"
                                                 "Motor,Seal leak,Fluid loss,7,Worn seal,8,4\n"),
              HasSubstr("row 3 (line 3), column 1 (item): item \"Motor\" differs"));
  EXPECT_THAT(problems_of(std::string(kHeader) + "Pump,Leak,Fluid loss,7,Leak,8,4\n"),
              HasSubstr("column 2 (failure_mode): id \"leak\" is already a cause"));
  EXPECT_THAT(problems_of(std::string(kHeader) + "Pump,\"Seal leak\"x,Fluid loss,7,Worn,8,4\n"),
              HasSubstr("ws.csv:2: malformed CSV"));
  EXPECT_THAT(problems_of("Failure mode,Effect,S,Cause,p_mode_given_cause\n"
                          "Leak,Loss,7,Worn,0.5\nJam,Loss,7,Worn,0.6\n"),
              HasSubstr("cause \"worn\": p_mode_given_cause sums to 1.1"));
  EXPECT_THAT(problems_of("Failure mode,Effect,S,severity_value,Cause,O\nLeak,Loss,9,0.1,Worn,8\n"),
              HasSubstr("S 9 does not match severity_value 0.1 (rating 2 on the scale)"));
}

TEST(Worksheet, ACalibratedWorksheetFlagsEntriesThatMovedBeyondTheirInterval) {
  FmeaGraph prior = load_preset("paper-misspecified");
  rate_detection(&prior, 5);
  const Tables truth = tables_from_graph(load_preset("paper-true"));
  CalibratedIntervals iv;
  iv.level = 0.95;
  // Intervals of +-0.01 around the truth: every entry the prior gets wrong by more is flagged.
  iv.cm_lower = (truth.w_cm.array() - 0.01).max(0.0);
  iv.cm_upper = (truth.w_cm.array() + 0.01).min(1.0);
  iv.me_lower = (truth.w_me.array() - 0.01).max(0.0);
  iv.me_upper = (truth.w_me.array() + 0.01).min(1.0);
  const std::string csv =
      calibrated_worksheet_csv(prior, truth, &iv, default_rating_scales());
  const auto records = parse_csv(csv, "cal.csv");
  const auto& h = records[0].fields;
  auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(h.begin(), h.end(), name) - h.begin());
  };
  const Tables p = tables_from_graph(prior);
  std::size_t flagged = 0;
  for (std::size_t i = 1; i < records.size(); ++i) {
    const auto& f = records[i].fields;
    const int c = *p.schema.cause_index(f[col("cause_id")]);
    const int m = *p.schema.mode_index(f[col("mode_id")]);
    const bool wrong = std::abs(p.w_cm(c, m) - truth.w_cm(c, m)) > 0.01;
    EXPECT_EQ(f[col("moved_mode")], wrong ? "yes" : "no") << "row " << i + 1;
    flagged += wrong;
    EXPECT_EQ(std::stod(f[col("p_mode_calibrated")]), truth.w_cm(c, m));
    const int o = std::stoi(f[col("occurrence_calibrated")]);
    EXPECT_EQ(o, default_rating_scales().occurrence_rating(truth.w_cm(c, m)));
    if (!f[col("detection")].empty()) {
      EXPECT_EQ(std::stoi(f[col("rpn_calibrated")]),
                std::stoi(f[col("severity")]) * o * std::stoi(f[col("detection")]));
    }
  }
  EXPECT_GT(flagged, 0u);
  // It reads back as the prior (the calibrated columns are ignored on import).
  EXPECT_EQ(canonical(parse_worksheet(csv, "cal.csv", default_rating_scales())),
            canonical(prior));
}

}  // namespace
}  // namespace fmea::semantics

namespace fmea::semantics {
namespace {

TEST(Worksheet, DetectionRatingsCarryOverToAGraphRebuiltFromTables) {
  FmeaGraph prior = load_preset("paper-misspecified");
  rate_detection(&prior, 9);
  FmeaGraph rebuilt = graph_from_tables(tables_from_graph(prior));
  EXPECT_FALSE(rebuilt == prior);  // tables hold no detection
  copy_detection(prior, &rebuilt);
  EXPECT_TRUE(rebuilt == prior);
}

}  // namespace
}  // namespace fmea::semantics
