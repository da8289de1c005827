#include "fmea/report/html_report.hpp"

#include "fmea/solvers/report.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace fmea::report {
namespace {

using semantics::FmeaGraph;
using semantics::Matrix;
using semantics::Tables;
using semantics::Vertex;
using semantics::WorksheetRow;

std::string fixed(double v, int digits = 3) {
  if (std::isnan(v)) return "";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string name_of(const std::string& id, const std::string& label) {
  return html_escape(label.empty() ? id : label + " (" + id + ")");
}

constexpr const char* kStyle = R"css(
body { font-family: "DejaVu Sans", Arial, sans-serif; margin: 2em; color: #222; max-width: 1200px; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0 1em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #f0f0f0; } td.text { text-align: left; }
tr.moved td { background: #fff1c9; }
.ap-H { color: #b00020; font-weight: bold; } .ap-M { color: #b36b00; } .ap-L { color: #2e7d32; }
.note { color: #555; font-size: 0.9em; } .graph { overflow-x: auto; border: 1px solid #ddd; }
.graph svg { max-width: 100%; height: auto; }
.side { display: flex; gap: 2em; flex-wrap: wrap; }
)css";

// Sets data-rendered once the page's parts are there, and lets the reader show only the moved
// rows; the browser test reads data-rendered from the DOM after the script ran.
constexpr const char* kScript = R"js(
(function () {
  var box = document.getElementById('only-moved');
  box.addEventListener('change', function () {
    document.querySelectorAll('table.entries tbody tr').forEach(function (tr) {
      tr.style.display = box.checked && !tr.classList.contains('moved') ? 'none' : '';
    });
  });
  var parts = document.querySelectorAll('table.entries, table.ranking, table.events').length;
  document.body.setAttribute('data-rendered', parts > 0 ? 'yes' : 'no');
  document.body.setAttribute('data-svg', document.querySelector('.graph svg') ? 'yes' : 'no');
})();
)js";

struct Entry {
  bool cm;
  int row, col;
  double prior, calibrated, lower, upper;
  bool moved;
};

// "[0.123, 0.456]" (appended piece by piece: GCC 12 warns wrongly of -Wrestrict on
// "[" + std::string).
std::string interval_text(double lower, double upper) {
  std::string text = "[";
  text += fixed(lower);
  text += ", ";
  text += fixed(upper);
  text += "]";
  return text;
}

}  // namespace


std::string html_report(const ReportInputs& in) {
  if (in.prior == nullptr) throw std::invalid_argument("html_report: no prior graph");
  const FmeaGraph& prior_graph = *in.prior;
  const Tables prior = semantics::tables_from_graph(prior_graph);
  const Tables& cal = in.calibrated;
  if (!prior.schema.same_nodes(cal.schema)) {
    throw std::invalid_argument(
        "html_report: the calibrated tables do not have the prior's causes, modes and effects");
  }
  const semantics::Schema& s = prior.schema;
  const auto* iv = in.intervals ? &*in.intervals : nullptr;

  // Every supported entry, with whether it moved.
  std::vector<Entry> entries;
  auto collect = [&](bool cm) {
    const Matrix& p = cm ? prior.w_cm : prior.w_me;
    const Matrix& c = cm ? cal.w_cm : cal.w_me;
    const auto& support = cm ? prior.cm_support : prior.me_support;
    for (int r = 0; r < p.rows(); ++r) {
      for (int k = 0; k < p.cols(); ++k) {
        if (!support(r, k)) continue;
        Entry e{cm, r, k, p(r, k), c(r, k), NAN, NAN, false};
        if (iv) {
          e.lower = (cm ? iv->cm_lower : iv->me_lower)(r, k);
          e.upper = (cm ? iv->cm_upper : iv->me_upper)(r, k);
          e.moved = !std::isnan(e.lower) && (e.prior < e.lower || e.prior > e.upper);
        } else {
          e.moved = std::abs(e.calibrated - e.prior) > in.moved_threshold;
        }
        entries.push_back(e);
      }
    }
  };
  collect(true);
  collect(false);
  auto entry_name = [&](const Entry& e) {
    return e.cm ? "P(" + s.mode_ids[e.col] + " | " + s.cause_ids[e.row] + ")"
                : "P(" + s.effect_ids[e.col] + " | " + s.mode_ids[e.row] + ")";
  };
  std::size_t moved = 0;
  for (const Entry& e : entries) moved += e.moved;

  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>"
    << html_escape(in.title) << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n";
  h << "<h1>" << html_escape(in.title) << "</h1>\n<p class=\"note\">Prior: "
    << html_escape(in.prior_source) << " &middot; calibrated: " << html_escape(in.calibrated_source);
  if (!in.events_source.empty()) h << " &middot; events: " << html_escape(in.events_source);
  h << "<br>" << s.num_causes() << " causes, " << s.num_modes() << " failure modes, "
    << s.num_effects() << " effects; " << entries.size() << " supported entries, " << moved
    << " moved";
  if (iv) {
    h << " (the prior's value outside the calibrated entry's " << fixed(100 * iv->level, 0)
      << "% interval, " << html_escape(iv->method) << ")";
  } else {
    h << " (|change| &gt; " << fixed(in.moved_threshold, 3) << "; no intervals: "
      << html_escape(in.intervals_note) << ")";
  }
  if (in.accuracy) {
    h << "<br><span class=\"accuracy\">Diagnostic accuracy (the probability that a report "
         "passing the confidence gate is right): "
      << html_escape(solvers::format_accuracy(*in.accuracy)) << "</span>";
  }
  h << "</p>\n";

  h << "<h2 id=\"graph\">The graph (calibrated)</h2>\n";
  if (!in.graph_svg.empty()) {
    h << "<div class=\"graph\">" << in.graph_svg << "</div>\n";
  } else {
    h << "<p class=\"note\">Not drawn: " << html_escape(in.graph_note) << "</p>\n";
  }

  h << "<h2 id=\"moved\">Entries that moved (" << moved << ")</h2>\n";
  if (moved == 0) {
    h << "<p>No entry moved.</p>\n";
  } else {
    h << "<table class=\"moved-entries\"><thead><tr><th>entry</th><th>prior</th>"
         "<th>calibrated</th><th>interval</th><th>change</th></tr></thead><tbody>\n";
    for (const Entry& e : entries) {
      if (!e.moved) continue;
      h << "<tr class=\"moved\"><td class=\"text\">" << html_escape(entry_name(e)) << "</td><td>"
        << fixed(e.prior) << "</td><td>" << fixed(e.calibrated) << "</td><td>"
        << (std::isnan(e.lower) ? std::string() : interval_text(e.lower, e.upper))
        << "</td><td>" << fixed(e.calibrated - e.prior) << "</td></tr>\n";
    }
    h << "</tbody></table>\n";
  }

  h << "<h2 id=\"tables\">Tables before and after</h2>\n<p><label><input type=\"checkbox\" "
       "id=\"only-moved\"> show only the moved entries</label></p>\n";
  for (bool cm : {true, false}) {
    h << "<h3>" << (cm ? "P(mode | cause), w_cm" : "P(effect | mode), w_me") << "</h3>\n"
      << "<table class=\"entries\" id=\"" << (cm ? "w_cm" : "w_me") << "\"><thead><tr><th>"
      << (cm ? "cause" : "mode") << "</th><th>" << (cm ? "mode" : "effect")
      << "</th><th>prior</th><th>calibrated</th><th>lower</th><th>upper</th><th>change</th>"
         "</tr></thead><tbody>\n";
    for (const Entry& e : entries) {
      if (e.cm != cm) continue;
      const std::string from = cm ? name_of(s.cause_ids[e.row], s.cause_labels[e.row])
                                  : name_of(s.mode_ids[e.row], s.mode_labels[e.row]);
      const std::string to = cm ? name_of(s.mode_ids[e.col], s.mode_labels[e.col])
                                : name_of(s.effect_ids[e.col], s.effect_labels[e.col]);
      h << "<tr" << (e.moved ? " class=\"moved\"" : "") << "><td class=\"text\">" << from
        << "</td><td class=\"text\">" << to << "</td><td>" << fixed(e.prior) << "</td><td>"
        << fixed(e.calibrated) << "</td><td>" << fixed(e.lower) << "</td><td>" << fixed(e.upper)
        << "</td><td>" << fixed(e.calibrated - e.prior) << "</td></tr>\n";
    }
    h << "</tbody></table>\n";
  }

  // Worksheet ranking: the prior's ratings, and the same rows with the calibrated occurrence.
  FmeaGraph after = semantics::graph_from_tables(cal);
  semantics::copy_detection(prior_graph, &after);
  h << "<h2 id=\"ranking\">Worksheet ranking before and after</h2>\n<p class=\"note\">One row "
       "per cause &rarr; mode &rarr; effect chain; S from the effect's severity, O from "
       "P(mode | cause), D from the worksheet; RPN = S &times; O &times; D, AP the action "
       "priority (scales: "
    << html_escape(in.scales.source.empty() ? "default" : in.scales.source)
    << "). Rows without a D rating are ranked by S &times; O after the rated ones.</p>\n"
       "<div class=\"side\">\n";
  for (int k = 0; k < 2; ++k) {
    const FmeaGraph& g = k == 0 ? prior_graph : after;
    const auto rows = semantics::rank_worksheet(semantics::worksheet_rows(g, in.scales));
    h << "<div><h3>" << (k == 0 ? "Before (prior)" : "After (calibrated)") << "</h3>\n"
      << "<table class=\"ranking\" id=\"ranking-" << (k == 0 ? "before" : "after")
      << "\"><thead><tr><th>#</th><th>cause &rarr; mode &rarr; effect</th><th>S</th><th>O</th>"
         "<th>D</th><th>RPN</th><th>AP</th></tr></thead><tbody>\n";
    for (std::size_t i = 0; i < rows.size() && i < in.ranking_rows; ++i) {
      const WorksheetRow& r = rows[i];
      const std::string ap = r.action_priority ? std::string(1, r.action_priority) : "";
      h << "<tr><td>" << i + 1 << "</td><td class=\"text\">"
        << html_escape(g.node(r.cause).id + " → " + g.node(r.mode).id + " → " +
                       g.node(r.effect).id)
        << "</td><td>" << r.s << "</td><td>" << r.o << "</td><td>"
        << (r.d > 0 ? std::to_string(r.d) : "") << "</td><td>"
        << (r.d > 0 ? std::to_string(r.rpn) : "") << "</td><td class=\"ap-" << ap << "\">" << ap
        << "</td></tr>\n";
    }
    h << "</tbody></table>\n";
    if (rows.size() > in.ranking_rows) {
      h << "<p class=\"note\">" << rows.size() - in.ranking_rows << " more rows</p>\n";
    }
    h << "</div>\n";
  }
  h << "</div>\n";

  h << "<h2 id=\"events\">Events per cause</h2>\n";
  if (in.events == nullptr) {
    h << "<p class=\"note\">No event log given (--events).</p>\n";
  } else {
    // Per cause: events (a cause belief counts fractionally), those passing the confidence gate,
    // and of those the ones reporting a mode and an effect.
    const int nc = s.num_causes();
    std::vector<double> given(nc, 0.0), passed(nc, 0.0), with_mode(nc, 0.0), with_effect(nc, 0.0);
    for (const semantics::Event& e : *in.events) {
      for (int c = 0; c < nc; ++c) {
        const double w = e.cause >= 0 ? (e.cause == c ? 1.0 : 0.0)
                                      : (e.cause_belief.size() == nc ? e.cause_belief[c] : 0.0);
        if (w == 0.0) continue;
        given[c] += w;
        if (e.confidence < in.tau_conf) continue;
        passed[c] += w;
        if (e.mode >= 0) with_mode[c] += w;
        if (e.effect >= 0) with_effect[c] += w;
      }
    }
    h << "<table class=\"events\"><thead><tr><th>cause</th><th>events</th><th>confidence &ge; "
      << fixed(in.tau_conf, 2) << "</th><th>with a mode</th><th>with an effect</th></tr></thead>"
         "<tbody>\n";
    auto count = [](double x) {
      return std::abs(x - std::round(x)) < 1e-9 ? std::to_string(std::llround(x)) : fixed(x, 1);
    };
    for (int c = 0; c < nc; ++c) {
      h << "<tr><td class=\"text\">" << name_of(s.cause_ids[c], s.cause_labels[c]) << "</td><td>"
        << count(given[c]) << "</td><td>" << count(passed[c]) << "</td><td>"
        << count(with_mode[c]) << "</td><td>" << count(with_effect[c]) << "</td></tr>\n";
    }
    h << "</tbody></table>\n<p class=\"note\">" << in.events->size()
      << " events in the log.</p>\n";
  }
  h << "<script>" << kScript << "</script>\n</body>\n</html>\n";
  return h.str();
}

}  // namespace fmea::report
