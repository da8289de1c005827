// libFuzzer harness for a checkpoint's state.json (make fuzz), also replayed by ctest from
// tests/fuzz/corpus/checkpoint_state. The reader (policy/src/checkpoint_state.cpp) has no
// LibTorch, so it is built here without the policy layer.
//
// Property: any text either reads as a checkpoint state or is refused with std::runtime_error; a
// format 1 state has no file list; a format 2 state writes back (with its own checksum) to text
// that reads as the same state. Any other exception, crash or sanitizer report is a finding.
#include "checkpoint_state.hpp"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace internal = fmea::policy::internal;
  const std::string text(reinterpret_cast<const char*>(data), size);
  internal::CheckpointState state;
  try {
    state = internal::parse_checkpoint_state(text, "state.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  if (state.format == 1) {
    if (!state.files.empty()) __builtin_trap();
    return 0;
  }
  const std::string again = internal::checkpoint_state_to_text(state);
  if (internal::checkpoint_state_to_text(internal::parse_checkpoint_state(again, "back.json")) !=
      again) {
    __builtin_trap();
  }
  return 0;
}
