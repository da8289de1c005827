// libFuzzer harness for one event-log line (make fuzz), also replayed by ctest from
// tests/fuzz/corpus/event_line.
//
// Property: a line is read (by the fast scanner or the full parser) or refused with a
// std::runtime_error naming the line; an event that reads formats back to a line that reads as the
// same event. Any other exception, crash or sanitizer report is a finding.
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/presets.hpp"
#include "fmea/semantics/tables.hpp"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

namespace {

const fmea::semantics::Schema& schema() {
  static const fmea::semantics::Schema s =
      fmea::semantics::tables_from_graph(fmea::semantics::load_preset("paper-true")).schema;
  return s;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string line(reinterpret_cast<const char*>(data), size);
  if (const auto nl = line.find('\n'); nl != std::string::npos) line.resize(nl);
  fmea::semantics::EventLog log;
  try {
    log = fmea::semantics::parse_event_log(line, schema(), {}, "fuzz.jsonl");
  } catch (const std::runtime_error&) {
    return 0;
  }
  for (const auto& event : log.events) {
    const std::string again = fmea::semantics::format_event(schema(), event);
    const auto back = fmea::semantics::parse_event_log(again, schema(), {}, "back.jsonl");
    if (back.events.size() != 1 || !(back.events[0] == event)) __builtin_trap();
  }
  return 0;
}
