// The one strict JSON reader every input file goes through (graphs, event lines, env configs,
// maps), so that all of them refuse the same things with the same kind of message.
//
// parse_json_strict() accepts RFC 8259 JSON and refuses, naming the source, the line and the
// column:
//   - a key that appears twice in one object (nlohmann would keep the last one silently);
//   - a NUL byte anywhere (nlohmann stops reading at one and ignores the rest);
//   - nesting deeper than `max_depth` arrays/objects, refused when the opening bracket is read,
//     before anything deeper is built (so no error path or destructor recurses over user data);
//   - input longer than `max_bytes`;
//   - a number that does not fit a double (1e400).
// read_input_file() refuses anything that is not a regular file (a folder, /dev/zero, a FIFO)
// and files larger than its limit, before reading them.
//
// The helpers below convert values with range checks (no wrapping) and describe values in errors
// without dump(), which recurses and can print megabytes.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace fmea::semantics {

struct StrictJsonLimits {
  // Arrays/objects inside each other; the formats of this project need at most 6.
  std::size_t max_depth = 64;
  // Bytes of JSON text (and of an input file read by read_input_file).
  std::size_t max_bytes = std::size_t{256} << 20;
};

// A refused input: what() is "source:line:column: problem" (or "source: problem").
class JsonInputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

nlohmann::json parse_json_strict(std::string_view text, const std::string& source,
                                 const StrictJsonLimits& limits = {});

// parse_json_strict for large documents made of long lists: each element of an array that is the
// value of a top-level key named in `streamed_keys` is handed to `on_element(key, index,
// element)` as soon as it is complete, and not kept (the returned document holds that array
// empty); `on_array_end(key)` follows its last element. The checks and messages are those of
// parse_json_strict. Peak memory is one element instead of the whole tree.
struct StreamedArrays {
  std::vector<std::string> keys;
  std::function<void(const std::string& key, std::size_t index, nlohmann::json&& element)>
      on_element;
  std::function<void(const std::string& key)> on_array_end;
};
nlohmann::json parse_json_strict(std::string_view text, const std::string& source,
                                 const StreamedArrays& streamed,
                                 const StrictJsonLimits& limits = {});

// The whole content of a regular file of at most `max_bytes` bytes; throws JsonInputError naming
// the file and the reason (missing, not a regular file, too large, read error with errno text).
std::string read_input_file(const std::string& path,
                            std::size_t max_bytes = StrictJsonLimits{}.max_bytes);
// Throws JsonInputError unless `path` is a regular file (following symlinks); what it is
// otherwise ("a directory", "a character device", ...) is named.
void require_regular_file(const std::string& path);

// The value of an integer JSON number within [min, max]; nullopt for anything else (a float, a
// string, an integer out of range). Never wraps.
std::optional<std::int64_t> json_int_in(const nlohmann::json& value, std::int64_t min,
                                        std::int64_t max);
// The value of a non-negative integer JSON number (up to 2^64 - 1); nullopt otherwise.
std::optional<std::uint64_t> json_uint64(const nlohmann::json& value);

// A short description for error messages: scalars as written (strings cut at 40 characters),
// containers as "an array of 3 entries" / "an object with 2 keys". Does not recurse.
std::string describe_json(const nlohmann::json& value);

// A double from the whole of `text` (no trailing characters, no leading space), finite; nullopt
// otherwise. For command-line values: "1abc", "nan", "inf" and "" are refused.
std::optional<double> parse_finite_double(std::string_view text);

}  // namespace fmea::semantics
