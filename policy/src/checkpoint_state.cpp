#include "checkpoint_state.hpp"

#include "fmea/semantics/strict_json.hpp"

#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <sys/stat.h>

namespace fmea::policy::internal {
namespace {

using nlohmann::json;

std::string hex32(std::uint32_t v) {
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08x", v);
  return buf;
}

std::optional<std::uint32_t> parse_hex32(const json& v) {
  if (!v.is_string()) return std::nullopt;
  const auto& s = v.get_ref<const std::string&>();
  if (s.size() != 8) return std::nullopt;
  std::uint32_t out = 0;
  for (const char c : s) {
    int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
    if (d < 0) return std::nullopt;
    out = out << 4 | static_cast<std::uint32_t>(d);
  }
  return out;
}

bool plain_file_name(const std::string& name) {
  if (name.empty() || name.size() > 64 || name[0] == '.') return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

// The fields common to both formats, in the order written.
json state_fields(const CheckpointState& s) {
  std::ostringstream rng;
  rng << s.rng;
  return {
      {"iteration", s.iteration},
      {"agent_steps", s.agent_steps},
      {"rng", rng.str()},
      {"value_norm", {s.value_norm[0], s.value_norm[1], s.value_norm[2]}},
      {"cost_norm", {s.cost_norm[0], s.cost_norm[1], s.cost_norm[2]}},
      {"lagrange", s.lagrange},
      {"world_size", s.world_size},
  };
}

}  // namespace

std::uint32_t crc32_of(std::string_view bytes) {
  uLong crc = ::crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths: feed at most 1 GiB at a time.
  while (!bytes.empty()) {
    const std::size_t n = std::min<std::size_t>(bytes.size(), std::size_t{1} << 30);
    crc = ::crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(n));
    bytes.remove_prefix(n);
  }
  return static_cast<std::uint32_t>(crc);
}

CheckpointFile describe_checkpoint_file(const std::string& name, std::string_view content) {
  return {name, content.size(), crc32_of(content)};
}

std::string checkpoint_state_to_text(const CheckpointState& state) {
  // The reader refuses a format 2 state without files (found by fuzzing: a format 1 state
  // written back as format 2 could not be read).
  if (state.files.empty()) throw std::logic_error("checkpoint state without its file list");
  json j = state_fields(state);
  j["format"] = kCheckpointFormat;
  json files = json::object();
  for (const auto& f : state.files) {
    files[f.name] = {{"bytes", f.bytes}, {"crc32", hex32(f.crc32)}};
  }
  j["files"] = std::move(files);
  j["crc32"] = hex32(crc32_of(j.dump()));
  return j.dump(2) + "\n";
}

CheckpointState parse_checkpoint_state(std::string_view text, const std::string& source) {
  const json state = semantics::parse_json_strict(text, source);
  if (!state.is_object()) throw std::runtime_error(source + ": expected a JSON object");
  auto fail = [&](const std::string& key, const std::string& expected) -> void {
    throw std::runtime_error(source + ": '" + key + "' must be " + expected +
                             (state.contains(key) ? ", got " + semantics::describe_json(state[key])
                                                  : " (missing)"));
  };
  static const char* const kKeys[] = {"format",    "iteration", "agent_steps", "rng",
                                      "value_norm", "cost_norm", "lagrange",    "world_size",
                                      "files",      "crc32"};
  for (const auto& item : state.items()) {
    const std::string& key = item.key();
    if (std::none_of(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return key == k; })) {
      throw std::runtime_error(source + ": unknown key '" + key.substr(0, 40) + "'");
    }
  }
  CheckpointState out;
  const auto int_field = [&](const char* key, std::int64_t min, std::int64_t max) {
    const auto v = state.contains(key) ? semantics::json_int_in(state[key], min, max) : std::nullopt;
    if (!v) {
      fail(key, "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    return *v;
  };
  out.format = state.contains("format")
                   ? static_cast<int>(int_field("format", kCheckpointFormat, kCheckpointFormat))
                   : 1;
  out.iteration = static_cast<int>(int_field("iteration", 0, std::numeric_limits<int>::max()));
  out.agent_steps = int_field("agent_steps", 0, std::numeric_limits<std::int64_t>::max());
  if (!state.contains("rng") || !state["rng"].is_string()) fail("rng", "the generator's state");
  {
    std::istringstream in(state["rng"].get<std::string>());
    in >> out.rng;
    // The standard stream form of mt19937_64 is 312 numbers and a position; anything else fails
    // or leaves text behind. (std::ws on a stream already at its end would set failbit.)
    bool ok = !in.fail();
    if (ok && !in.eof()) {
      in >> std::ws;
      ok = in.eof();
    }
    if (!ok) fail("rng", "the generator's state (312 words and a position)");
  }
  const auto normalizer = [&](const char* key, std::array<double, 3>* to) {
    const auto& v = state.contains(key) ? state[key] : json();
    bool ok = v.is_array() && v.size() == 3;
    for (std::size_t i = 0; ok && i < 3; ++i) {
      ok = v[i].is_number() && std::isfinite(v[i].get<double>());
      if (ok) (*to)[i] = v[i].get<double>();
    }
    ok = ok && (*to)[0] >= 0 && (*to)[2] >= 0;
    if (!ok) fail(key, "[count >= 0, mean, M2 >= 0] (3 finite numbers)");
  };
  normalizer("value_norm", &out.value_norm);
  normalizer("cost_norm", &out.cost_norm);
  if (!state.contains("lagrange") || !state["lagrange"].is_number() ||
      !std::isfinite(state["lagrange"].get<double>()) || state["lagrange"].get<double>() < 0) {
    fail("lagrange", "a finite number >= 0");
  }
  out.lagrange = state["lagrange"].get<double>();
  if (state.contains("world_size")) {
    out.world_size = static_cast<int>(int_field("world_size", 1, 1 << 20));
  }
  if (out.format == 1) {
    for (const char* key : {"files", "crc32"}) {
      if (state.contains(key)) {
        throw std::runtime_error(source + ": '" + key + "' without \"format\": " +
                                 std::to_string(kCheckpointFormat));
      }
    }
    return out;
  }
  if (!state.contains("files") || !state["files"].is_object() || state["files"].empty()) {
    fail("files", "an object of file name -> {\"bytes\", \"crc32\"}");
  }
  for (const auto& [name, record] : state["files"].items()) {
    const std::string field = "files." + name.substr(0, 64);
    if (!plain_file_name(name)) {
      throw std::runtime_error(source + ": '" + field +
                               "': expected a plain file name inside the checkpoint folder");
    }
    const auto bytes = record.is_object() && record.size() == 2 && record.contains("bytes")
                           ? semantics::json_int_in(record["bytes"], 0,
                                                    std::numeric_limits<std::int64_t>::max())
                           : std::nullopt;
    const auto crc = record.is_object() && record.contains("crc32")
                         ? parse_hex32(record["crc32"])
                         : std::nullopt;
    if (!bytes || !crc) {
      throw std::runtime_error(source + ": '" + field +
                               "' must be {\"bytes\": an integer >= 0, \"crc32\": 8 lowercase "
                               "hex digits}, got " +
                               semantics::describe_json(record));
    }
    out.files.push_back({name, static_cast<std::uint64_t>(*bytes), *crc});
  }
  const auto recorded = state.contains("crc32") ? parse_hex32(state["crc32"]) : std::nullopt;
  if (!recorded) fail("crc32", "8 lowercase hex digits");
  json rest = state;
  rest.erase("crc32");
  const std::uint32_t actual = crc32_of(rest.dump());
  if (actual != *recorded) {
    throw std::runtime_error(source + ": damaged: its content's CRC-32 is " + hex32(actual) +
                             ", the recorded one (\"crc32\") " + hex32(*recorded));
  }
  return out;
}

CheckpointState read_checkpoint_state(const std::string& path) {
  semantics::require_regular_file(path);  // stat before open: a FIFO would block the open
  return parse_checkpoint_state(semantics::read_input_file(path, 1 << 20), path);
}

std::string read_verified_file(const std::string& dir, const CheckpointFile& file) {
  const std::string path = dir + "/" + file.name;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int err = errno;
    throw std::runtime_error(path + ": checkpoint file listed in state.json cannot be read: " +
                             std::strerror(err));
  }
  // Before any open: a FIFO would block it. The message names what it is (a FIFO, a folder).
  if (!S_ISREG(st.st_mode)) semantics::require_regular_file(path);
  if (static_cast<std::uint64_t>(st.st_size) != file.bytes) {
    throw std::runtime_error(path + ": damaged: " + std::to_string(st.st_size) +
                             " bytes, state.json records " + std::to_string(file.bytes) +
                             (static_cast<std::uint64_t>(st.st_size) < file.bytes ? " (truncated)"
                                                                                  : ""));
  }
  std::string content =
      semantics::read_input_file(path, std::max<std::size_t>(file.bytes, 1));
  if (content.size() != file.bytes) {
    throw std::runtime_error(path + ": changed while being read (" +
                             std::to_string(content.size()) + " bytes, state.json records " +
                             std::to_string(file.bytes) + ")");
  }
  const std::uint32_t crc = crc32_of(content);
  if (crc != file.crc32) {
    throw std::runtime_error(path + ": damaged: CRC-32 " + hex32(crc) + ", state.json records " +
                             hex32(file.crc32));
  }
  return content;
}

}  // namespace fmea::policy::internal
