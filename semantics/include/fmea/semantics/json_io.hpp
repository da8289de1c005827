// The JSON graph format (docs/formats.md):
//
//   { "name": "...",
//     "causes":  [{"id": "slippery_terrain", "label": "Slippery terrain"}],
//     "modes":   [{"id": "slip"}],
//     "effects": [{"id": "delay", "severity": 0.2}],
//     "links":   [{"from": "slippery_terrain", "to": "slip", "p": 0.7}],
//     "normalize": false }
//
// Reading validates: malformed JSON (with line and column), unknown keys or wrong types,
// unknown or duplicate ids, bad id syntax and every FmeaGraph::validate() problem are reported in
// one GraphError whose lines start with the source name. No graph is returned on error.
// Writing then reading gives back an equal graph, and writing again gives the same text.
#pragma once

#include "fmea/semantics/graph.hpp"

#include <nlohmann/json_fwd.hpp>

#include <cstddef>
#include <string>

namespace fmea::semantics {

// The largest graph file load_graph reads (64 MiB, about 500k nodes with labels).
inline constexpr std::size_t kMaxGraphFileBytes = std::size_t{64} << 20;

// Parses `text` with parse_json_strict (strict_json.hpp: duplicate keys, NUL bytes, nesting
// deeper than 64 are refused); `source` names it in errors (a file name, "<string>").
FmeaGraph parse_graph(const std::string& text, const std::string& source = "<string>");
// The same from an already parsed document (e.g. a graph inline in an env config).
FmeaGraph graph_from_json(const nlohmann::json& doc, const std::string& source);
// Reads and parses a file; a missing file, one that is not a regular file, or one larger than
// kMaxGraphFileBytes is a GraphError naming it.
FmeaGraph load_graph(const std::string& path);
// A file path or a preset name (see presets.hpp): presets are tried when no such file exists.
FmeaGraph load_graph_or_preset(const std::string& path_or_preset);

nlohmann::json graph_to_json(const FmeaGraph& graph);
// Pretty-printed JSON text with a trailing newline.
std::string graph_to_string(const FmeaGraph& graph);
// Writes atomically: a temporary file beside `path`, then rename. Throws std::runtime_error.
void save_graph(const FmeaGraph& graph, const std::string& path);

// Writes `content` to `path` atomically (temporary file in the same folder, then rename). An
// existing file keeps its permission bits; an existing folder, device or FIFO is refused. Errors
// throw std::runtime_error naming the path and the reason (strerror of the failing call); on
// error the previous content of `path` is intact and the temporary file removed.
void write_file_atomic(const std::string& path, const std::string& content);
// Appends `text` to `path` (created if missing) with one write(2) on an O_APPEND descriptor, so
// that a log row is never interleaved with or cut by another writer's; short writes are retried.
// Throws std::runtime_error naming the path and the reason.
void append_to_file(const std::string& path, const std::string& text);
// Reads a whole regular file of at most 256 MiB (read_input_file in strict_json.hpp); throws
// std::runtime_error naming the file if it cannot.
std::string read_file(const std::string& path);

}  // namespace fmea::semantics
