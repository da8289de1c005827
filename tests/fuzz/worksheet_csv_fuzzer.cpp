// libFuzzer harness for the FMEA worksheet reader (CSV through libcsv, then the worksheet
// checks), also built with replay_main.cpp as a ctest over tests/fuzz/corpus/worksheet_csv.
//
// Property: any input either reads as a graph or is refused with a GraphError; a graph that
// reads exports to a worksheet that reads back to a graph with the same nodes and links. Any other
// exception, crash or sanitizer report is a finding.
#include "fmea/semantics/worksheet.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace fmea::semantics;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const RatingScales& scales = default_rating_scales();
  FmeaGraph graph;
  try {
    graph = parse_worksheet(text, "fuzz.csv", scales);
  } catch (const GraphError&) {
    return 0;
  }
  const FmeaGraph back = parse_worksheet(worksheet_csv(graph, scales), "back.csv", scales);
  if (back.causes().size() != graph.causes().size() ||
      back.modes().size() != graph.modes().size() ||
      back.effects().size() != graph.effects().size() || back.num_links() != graph.num_links()) {
    __builtin_trap();
  }
  return 0;
}
