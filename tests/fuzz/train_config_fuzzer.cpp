// libFuzzer harness for the training config reader (make fuzz), also replayed by ctest from
// tests/fuzz/corpus/train_config. policy/src/config.cpp has no LibTorch, so it is built here
// without the policy layer.
//
// Property: any text either reads as a TrainConfig or is refused with std::invalid_argument or
// std::runtime_error (is_valid() may then reject it, without crashing); a config that reads
// writes back to JSON that reads as the same config. Any other exception, crash or sanitizer
// report is a finding.
#include "fmea/policy/config.hpp"
#include "fmea/semantics/strict_json.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  fmea::policy::TrainConfig config;
  try {
    config = fmea::policy::config_from_json(fmea::semantics::parse_json_strict(text, "fuzz.json"),
                                            "fuzz.json");
  } catch (const std::invalid_argument&) {
    return 0;
  } catch (const std::runtime_error&) {
    return 0;
  }
  std::string error;
  (void)config.is_valid(&error);
  const nlohmann::json again = fmea::policy::config_to_json(config);
  if (fmea::policy::config_to_json(fmea::policy::config_from_json(again, "back.json")) != again) {
    __builtin_trap();
  }
  return 0;
}
