// libFuzzer harness for the env config reader (make fuzz), also replayed by ctest from
// tests/fuzz/corpus/env_config.
//
// Property: any text either reads as a valid EnvConfig or is refused with std::invalid_argument
// or std::runtime_error; a config that reads writes back to JSON that reads again and writes the
// same text. Any other exception, crash or sanitizer report is a finding.
#include "fmea/env/config.hpp"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fmea::env::EnvConfig config;
  try {
    config = fmea::env::env_config_from_json(text, "fuzz.json");
  } catch (const std::invalid_argument&) {
    return 0;
  } catch (const std::runtime_error&) {
    return 0;
  }
  const std::string again = fmea::env::env_config_to_json(config);
  if (fmea::env::env_config_to_json(fmea::env::env_config_from_json(again, "back.json")) != again) {
    __builtin_trap();
  }
  return 0;
}
