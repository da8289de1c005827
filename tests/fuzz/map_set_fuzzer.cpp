// libFuzzer harness for the map and map-set reader (make fuzz), also replayed by ctest from
// tests/fuzz/corpus/map_set.
//
// Property: any text either reads as a map set or is refused with std::invalid_argument or
// std::runtime_error; a set that reads writes back to JSON that reads again and writes the same
// text. Any other exception, crash or sanitizer report is a finding.
#include "fmea/env/map.hpp"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fmea::env::MapSet set;
  try {
    set = fmea::env::parse_map_set(text, "fuzz.json");
  } catch (const std::invalid_argument&) {
    return 0;
  } catch (const std::runtime_error&) {
    return 0;
  }
  const std::string again = fmea::env::map_set_to_json(set);
  if (fmea::env::map_set_to_json(fmea::env::parse_map_set(again, "back.json")) != again) {
    __builtin_trap();
  }
  return 0;
}
