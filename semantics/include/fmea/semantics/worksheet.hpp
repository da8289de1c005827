// FMEA worksheets: another serialization of the typed graph, one CSV row per cause -> failure
// mode -> effect chain with the ratings reliability engineers use (Severity S, Occurrence O,
// Detection D, each 1-10; RPN = S x O x D; the AIAG-VDA Action Priority H/M/L). The layout and
// the rating scales are documented in docs/formats.md ("FMEA worksheet") and docs/worksheets.md.
//
//   RatingScales scales = default_rating_scales();        // or load_rating_scales("my.json")
//   FmeaGraph g = load_worksheet("pump.csv", scales);      // checks what a graph checks
//   write_file_atomic("pump-out.csv", worksheet_csv(g, scales));
//
// Ratings map to the graph through the scales: S -> the effect's severity in [0, 1], O -> a
// weight of the mode among the cause's modes (the weights of a cause are normalized into
// P(mode | cause)), D -> the detection rating of the cause -> mode link. A row may give the exact
// numbers instead (severity_value, p_mode_given_cause, p_effect_given_mode); the export always
// writes them, so export -> import gives the graph back.
#pragma once

#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/tables.hpp"

#include <array>
#include <string>
#include <vector>

namespace fmea::semantics {

// Rating scales: what each rating 1..10 means as a number, and the action priority table.
struct RatingScales {
  struct Level {
    double value = 0.0;   // severity in [0, 1] (S) or weight in [0, 1] (O); unused for D
    std::string meaning;  // for people
  };
  std::string name;
  std::string source;                       // file it was read from, "" for the default
  std::array<Level, 10> severity;           // [r - 1]: rating r; values strictly increasing
  std::array<Level, 10> occurrence;         // [r - 1]: rating r; values strictly increasing
  std::array<std::string, 10> detection;    // meanings
  // [s - 1][o - 1][d - 1]: 'H', 'M' or 'L'.
  std::array<std::array<std::array<char, 10>, 10>, 10> action_priority{};

  // The rating of a severity value / of P(mode | cause): the level whose value is nearest, with
  // boundaries at the midpoints of neighbouring values (severity) or at their geometric means
  // (occurrence, whose scale is logarithmic; half the next value above a level of 0).
  int severity_rating(double severity) const;
  int occurrence_rating(double p) const;
  // 'H', 'M' or 'L' for ratings 1..10.
  char priority(int severity, int occurrence, int detection) const;
};

// The scales shipped in semantics/scales/default.json (compiled in).
const RatingScales& default_rating_scales();
// Reads a scales file (format "fmeanet-rating-scales", docs/formats.md). Throws GraphError naming
// the file and every problem (a missing rating, values not increasing, a severity outside [0, 1],
// an (S, O, D) no action priority rule covers).
RatingScales parse_rating_scales(const std::string& text, const std::string& source);
RatingScales load_rating_scales(const std::string& path);

// One worksheet row: a cause -> mode -> effect chain of a graph, with its ratings.
struct WorksheetRow {
  Vertex cause = 0, mode = 0, effect = 0;
  double p_mode = 0.0;    // P(mode | cause)
  double p_effect = 0.0;  // P(effect | mode)
  double severity = 0.0;  // of the effect
  int s = 0, o = 0;       // ratings
  int d = 0;              // detection rating, 0 = not rated
  int rpn = 0;            // s * o * d, 0 when d is not rated
  char action_priority = 0;  // 'H', 'M', 'L'; 0 when d is not rated
};

// Every chain of a validated graph, causes in graph order, then modes, then effects. Modes that
// no cause leads to and effects that no mode leads to get no row.
std::vector<WorksheetRow> worksheet_rows(const FmeaGraph& graph, const RatingScales& scales);

// The rows of the worksheet ranking: by RPN, largest first (then by S, then O); rows without a
// detection rating by S x O after the rated ones.
std::vector<WorksheetRow> rank_worksheet(std::vector<WorksheetRow> rows);

// The worksheet of a graph as CSV text (the header and one row per chain, CRLF line ends).
// A mode no cause leads to gets a row with empty cause columns, an effect no mode leads to one
// with empty cause and mode columns, so that import gives the same graph back.
std::string worksheet_csv(const FmeaGraph& graph, const RatingScales& scales);

// Parses a worksheet. Columns are found by their header (docs/formats.md; case, spaces and '-'
// do not matter); unknown columns are refused. Every problem is collected and thrown in one
// GraphError whose lines read "FILE: row R (line L), column C (name): problem": an unknown
// rating, a missing S, ratings that disagree between rows of one cause -> mode link, a cause whose
// occurrences cannot be normalized (every rating maps to 0), then what FmeaGraph::validate finds.
// The graph's name is the `item` column (one value for the whole sheet) or `name_if_no_item`.
// Remarks that are not errors (P(effect | mode) split evenly where not given) go to *notes.
FmeaGraph parse_worksheet(const std::string& text, const std::string& source,
                          const RatingScales& scales, const std::string& name_if_no_item = "",
                          std::vector<std::string>* notes = nullptr);
// Reads a file (at most 64 MiB); the name defaults to the file's stem.
FmeaGraph load_worksheet(const std::string& path, const RatingScales& scales,
                         std::vector<std::string>* notes = nullptr);

// Copies the detection ratings of `from`'s cause -> mode links onto the same links of `to` (by
// id; links `to` lacks are skipped): tables carry no detection, so a graph rebuilt from
// calibrated tables gets the prior's ratings back this way.
void copy_detection(const FmeaGraph& from, FmeaGraph* to);

// Intervals of calibrated entries: cm_* |C| x |M| like Tables::w_cm, me_* |M| x |E| like w_me
// (NaN where there is none).
struct CalibratedIntervals {
  double level = 0.0;
  Matrix cm_lower, cm_upper, me_lower, me_upper;
};

// The worksheet after calibration: each row of the prior's worksheet with the calibrated
// P(mode | cause) and P(effect | mode) beside the expert's, old and new O, RPN and action
// priority, the intervals of the calibrated entries when `intervals` is given, and
// moved_mode / moved_effect = yes when the prior's entry lies outside its interval (the
// probability moved by more than its uncertainty; empty without intervals). `calibrated` must
// have the prior's nodes (Schema::same_nodes); std::invalid_argument otherwise.
std::string calibrated_worksheet_csv(const FmeaGraph& prior, const Tables& calibrated,
                                     const CalibratedIntervals* intervals,
                                     const RatingScales& scales);

}  // namespace fmea::semantics
