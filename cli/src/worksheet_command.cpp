// `fmeanet worksheet import|export`: FMEA worksheets (CSV) to and from the JSON graph, through
// rating scales (docs/worksheets.md).
#include "commands.hpp"
#include "values.hpp"

#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/printable.hpp"
#include "fmea/semantics/worksheet.hpp"

#include <algorithm>
#include <iostream>
#include <memory>

namespace fmea::cli {
namespace {

using namespace fmea::semantics;

struct WorksheetArgs {
  std::string in;
  std::string out;
  std::string scales;
};

}  // namespace

RatingScales load_scales_or_default(const std::string& path) {
  if (path.empty()) return default_rating_scales();
  try {
    return load_rating_scales(path);
  } catch (const GraphError& e) {
    throw CliError(std::string("--scales: ") + e.what());
  }
}

void register_worksheet_commands(CLI::App& app) {
  auto* ws = app.add_subcommand("worksheet", "FMEA worksheets (CSV) to and from graphs");
  ws->require_subcommand(1);

  auto i = std::make_shared<WorksheetArgs>();
  auto* imp = ws->add_subcommand("import", "Read a worksheet (CSV) and write the graph (JSON)");
  imp->add_option("worksheet", i->in, "worksheet to read (CSV)")->required();
  imp->add_option("--out", i->out, "graph to write (JSON)")->required();
  imp->add_option("--scales", i->scales, "rating scales (JSON; default: the shipped ones)");
  imp->callback([i] {
    refuse_outputs_over_inputs({{i->out, "--out"}}, {{i->in, "worksheet"}, {i->scales, "--scales"}});
    refuse_non_regular_output(i->out, "--out");
    const RatingScales scales = load_scales_or_default(i->scales);
    std::vector<std::string> notes;
    const FmeaGraph g = load_worksheet(i->in, scales, &notes);
    for (const auto& n : notes) std::cout << "note: " << printable(n) << "\n";
    save_graph(g, i->out);
    std::cout << "read " << i->in << ": " << g.causes().size() << " causes, " << g.modes().size()
              << " modes, " << g.effects().size() << " effects, " << g.num_links()
              << " links\nwrote " << i->out << "\n";
  });

  auto e = std::make_shared<WorksheetArgs>();
  auto* exp = ws->add_subcommand("export", "Write the worksheet (CSV) of a graph");
  exp->add_option("graph", e->in, "graph: JSON file or preset name")->required();
  exp->add_option("--out", e->out, "worksheet to write (CSV)")->required();
  exp->add_option("--scales", e->scales, "rating scales (JSON; default: the shipped ones)");
  exp->callback([e] {
    refuse_outputs_over_inputs({{e->out, "--out"}}, {{e->in, "graph"}, {e->scales, "--scales"}});
    refuse_non_regular_output(e->out, "--out");
    const RatingScales scales = load_scales_or_default(e->scales);
    const FmeaGraph g = load_graph_or_preset(e->in);
    const std::string csv = worksheet_csv(g, scales);
    write_file_atomic(e->out, csv);
    std::cout << "wrote " << e->out << " ("
              << std::count(csv.begin(), csv.end(), '\n') - 1 << " rows)\n";
  });
}

}  // namespace fmea::cli
