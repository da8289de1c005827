// A checkpoint's state.json (docs/formats.md, "Checkpoint folder"): the trainer's scalar state and
// the manifest of every other file of the checkpoint, each with its size and zlib CRC-32. No
// LibTorch here, so that the reader can be fuzzed (tests/fuzz/checkpoint_state_fuzzer.cpp).
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace fmea::policy::internal {

// The state.json layout this code writes. Format 1 (no "format" key) had no checksums.
inline constexpr int kCheckpointFormat = 2;

// One file of a checkpoint folder as recorded at save time.
struct CheckpointFile {
  std::string name;  // a plain file name inside the folder ([A-Za-z0-9._-], no leading '.')
  std::uint64_t bytes = 0;
  std::uint32_t crc32 = 0;
};

struct CheckpointState {
  int format = kCheckpointFormat;
  int iteration = 0;
  std::int64_t agent_steps = 0;
  std::mt19937_64 rng;
  std::array<double, 3> value_norm{}, cost_norm{};  // count, mean, M2
  double lagrange = 0.0;
  int world_size = 1;
  std::vector<CheckpointFile> files;  // empty in format 1
};

// zlib's CRC-32 of `bytes`.
std::uint32_t crc32_of(std::string_view bytes);

// The record of a file's content (its name, size and CRC-32).
CheckpointFile describe_checkpoint_file(const std::string& name, std::string_view content);

// state.json's text for `state` (format 2): its fields, "files", and "crc32", the CRC-32 of the
// compact dump of every other key, so that a flipped digit in state.json itself is caught too.
// std::logic_error if `state.files` is empty.
std::string checkpoint_state_to_text(const CheckpointState& state);

// Reads state.json text strictly (semantics/strict_json.hpp) and checks every field: unknown
// keys, types, ranges (iteration, agent_steps >= 0, the RNG exactly the generator's stream form,
// normalizers finite with count, M2 >= 0, lagrange finite >= 0, world_size >= 1), the file
// names, then its own "crc32". Throws std::runtime_error naming `source`, the field and what was
// expected. Format 1 text (no "format", "files" or "crc32") reads with `files` empty.
CheckpointState parse_checkpoint_state(std::string_view text, const std::string& source);
CheckpointState read_checkpoint_state(const std::string& path);

// The content of `dir`/`file.name`, read once and checked against the record: present, a regular
// file, of the recorded size and CRC-32; std::runtime_error names the file and what differs.
std::string read_verified_file(const std::string& dir, const CheckpointFile& file);

}  // namespace fmea::policy::internal
