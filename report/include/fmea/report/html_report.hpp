// The report of a calibration for people: one self-contained HTML file (inline CSS, the graph as
// inline SVG drawn by Graphviz, a few lines of inline script; nothing fetched from a network).
//
//   ReportInputs in{...};                      // prior, calibrated tables, intervals, events
//   const GraphDrawing drawing = draw_graph(calibrated_graph);
//   in.graph_svg = drawing.svg;                // or empty, and the reason in the note:
//   in.graph_note = drawing.note;              // the rest of the report is kept
//   write_file_atomic("report.html", html_report(in));
//
// Sections: the graph; the tables before and after with each entry's interval; the entries that
// moved (the prior's value outside the interval; without intervals, |change| above a threshold);
// the worksheet ranking (RPN, action priority) before and after; event counts per cause.
#pragma once

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/printable.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/semantics/worksheet.hpp"
#include "fmea/solvers/intervals.hpp"

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmea::report {

struct ReportInputs {
  std::string title = "FMEA calibration report";
  // The prior as a graph (labels, detection ratings) and the calibrated tables (prior's nodes).
  const semantics::FmeaGraph* prior = nullptr;
  semantics::Tables calibrated;
  // Where they came from, shown in the header.
  std::string prior_source, calibrated_source, events_source;
  // Intervals of the calibrated entries, or nullopt with the reason in intervals_note.
  std::optional<solvers::EntryIntervals> intervals;
  std::string intervals_note;
  // The diagnostic accuracies the calibration's noise model used (estimated from the log's
  // audits, given or assumed), shown under the header; nullopt: not known (no event log).
  std::optional<solvers::DiagnosticAccuracy> accuracy;
  // The event log, if given (counts per cause), and the confidence gate that was used.
  const std::vector<semantics::Event>* events = nullptr;
  double tau_conf = 0.5;
  // |change| above which an entry counts as moved when there are no intervals.
  double moved_threshold = 0.05;
  semantics::RatingScales scales = semantics::default_rating_scales();
  // Inline SVG of the graph (dot_to_svg); empty: the section says why (graph_note).
  std::string graph_svg;
  std::string graph_note;
  // Rows of each worksheet ranking shown (the rest are counted).
  std::size_t ranking_rows = 25;
};

// The page. Throws std::invalid_argument if prior is null or the tables' nodes differ from it.
std::string html_report(const ReportInputs& inputs);

// What Graphviz is asked to draw, and for how long.
struct DrawingLimits {
  // Nodes + links drawn at most. dot's layout time grows faster than the graph: measured with
  // `dot -Tsvg` (Graphviz 2.43) on the shared 2-core machine (load about 5), 0.2 s for the
  // paper's 6 x 5 x 4 graph (65 nodes and links), 0.7 s at 860 (20 x 20 x 20, dense), 2.3 s at
  // 1,890 (30 x 30 x 30), 2.7 s at 3,002 (1 cause x 1,000 modes x 1 effect), 9 s at 3,320
  // (40 x 40 x 40), 16 s at 5,150 (50 x 50 x 50), 33 s at 9,002 (1 x 3,000 x 1); a 1 x 100,000
  // x 1 graph would take hours. 2,500 keeps a drawing within seconds, and a graph that large is
  // no longer readable as a picture anyway (the report's tables hold every entry).
  std::size_t max_elements = 2500;
  // dot is killed after this long (seconds, > 0): a bound for layouts slower than their size.
  double timeout_seconds = 30.0;
};

// A drawing that was not made: the graph is larger than DrawingLimits::max_elements (refused
// before dot starts), or dot did not finish within the timeout (killed). what() says which, with
// the size.
class DrawingSkipped : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Graphviz: runs `dot -Tsvg` on `dot_text` and returns the <svg> element (the XML prolog and
// doctype removed). The text goes to dot through a pipe and the SVG comes back through one: no
// temporary file, so nothing is left behind when the process is interrupted or killed (a dot
// orphaned that way ends at its next write). Throws DrawingSkipped when the text has more than
// limits.max_elements statements (nodes, links and attributes; dot is not started) or dot runs
// longer than limits.timeout_seconds (it is killed), and std::runtime_error naming what failed
// otherwise ("dot" not found: install Debian's graphviz; dot's exit status and message).
std::string dot_to_svg(const std::string& dot_text, const DrawingLimits& limits = {});

// The graph section of a report: `svg` (dot_to_svg of graph.to_dot()), or an empty `svg` and a
// `note` saying why it was not drawn (too large: its nodes and links and the limit; dot's time
// limit). Other failures of dot_to_svg are thrown.
struct GraphDrawing {
  std::string svg;
  std::string note;
};
GraphDrawing draw_graph(const semantics::FmeaGraph& graph, const DrawingLimits& limits = {});

// Text with &, <, >, " and ' escaped for HTML (semantics/printable.hpp).
using semantics::html_escape;

}  // namespace fmea::report
