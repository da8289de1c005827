// libFuzzer harness for the graph JSON reader (make fuzz), also built with replay_main.cpp as a
// ctest that replays the corpus in tests/fuzz/corpus/graph_json.
//
// Property: any input either reads as a graph or is refused with a GraphError; a graph that reads
// writes back to text that reads as an equal graph, and draws as DOT. Any other exception, crash
// or sanitizer report is a finding.
#include "fmea/semantics/json_io.hpp"

#include <cstddef>
#include <cstdint>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fmea::semantics::FmeaGraph graph;
  try {
    graph = fmea::semantics::parse_graph(text, "fuzz.json");
  } catch (const fmea::semantics::GraphError&) {
    return 0;
  }
  const auto back = fmea::semantics::parse_graph(fmea::semantics::graph_to_string(graph), "back");
  if (!(back == graph)) __builtin_trap();
  (void)graph.to_dot();
  return 0;
}
