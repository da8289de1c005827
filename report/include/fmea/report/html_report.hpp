// The report of a calibration for people: one self-contained HTML file (inline CSS, the graph as
// inline SVG drawn by Graphviz, a few lines of inline script; nothing fetched from a network).
//
//   ReportInputs in{...};                      // prior, calibrated tables, intervals, events
//   in.graph_svg = dot_to_svg(calibrated_graph.to_dot());
//   write_file_atomic("report.html", html_report(in));
//
// Sections: the graph; the tables before and after with each entry's interval; the entries that
// moved (the prior's value outside the interval; without intervals, |change| above a threshold);
// the worksheet ranking (RPN, action priority) before and after; event counts per cause.
#pragma once

#include "fmea/semantics/events.hpp"
#include "fmea/semantics/graph.hpp"
#include "fmea/semantics/tables.hpp"
#include "fmea/semantics/worksheet.hpp"
#include "fmea/solvers/intervals.hpp"

#include <optional>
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

// Graphviz: runs `dot -Tsvg` on `dot_text` and returns the <svg> element (the XML prolog and
// doctype removed). Throws std::runtime_error naming what failed ("dot" not found: install
// Debian's graphviz; dot's exit status and message).
std::string dot_to_svg(const std::string& dot_text);

// Text with &, <, >, " and ' escaped for HTML.
std::string html_escape(const std::string& text);

}  // namespace fmea::report
