// Checks on command-line values and paths shared by the `fmeanet` commands.
//
// CLI11 2.1 converts an unsigned option with strtoull, so "-1" becomes 2^64 - 1 and
// "99999999999999999999" silently becomes 2^64 - 1; it reads "0x10" and "010" as 16 and 8, and a
// double option accepts "nan" and "inf". These validators check the text first; CLI11 reports a
// refusal as "--flag: <message>".
#pragma once

#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace fmea::cli {

// A finite decimal number, the whole value ("1abc", "nan", "inf", "" refused).
CLI::Validator finite_number();
// A decimal integer within [min, max] (no sign for min >= 0, no base prefix, no spaces).
CLI::Validator integer_in(std::int64_t min, std::int64_t max);
// The same for unsigned options up to 2^64 - 1.
CLI::Validator unsigned_in(std::uint64_t min, std::uint64_t max);

// A path a command reads or writes, with the flag (or argument) that named it, for messages.
// `folder`: an input folder (a checkpoint), or an output folder whose files the command replaces.
struct PathArg {
  std::string path;
  std::string flag;
  bool folder = false;
};

// The one check of every command, both front ends, before any work: no output destroys an input.
// Throws CliError naming both when an output is an input file (through another spelling or a
// link), lies inside an input folder, or holds an input inside an output folder, and when two
// outputs are the same file. Outputs that go inside a folder the command writes (train's
// config.json, frontier's frontier.png) are listed one by one. Empty paths are ignored; an input
// that names a preset rather than a file matches no output.
void refuse_outputs_over_inputs(const std::vector<PathArg>& outputs,
                                const std::vector<PathArg>& inputs);

// The front ends' reports of what went wrong, both with every byte a terminal could act on
// escaped (semantics::printable: a message quotes input, which may hold ESC or BEL bytes).
// A CLI11 parse error as CLI11 prints it (help and version unchanged), returning its exit code;
// for words left unparsed, a line "--num: did you mean '--n'?" per word near enough to one of the
// command's flags (or, for a word that is no flag, its subcommands):
int exit_on_parse_error(CLI::App& app, const CLI::ParseError& e);
// Any other error: "fmeanet: error: MESSAGE" on stderr; returns 1.
int exit_on_error(const std::exception& e);

// Throws CliError when `path` exists and is not a regular file (a folder, a device): checked
// before any work, so that a long run does not end in "cannot replace". Empty paths are ignored.
void refuse_non_regular_output(const std::string& path, const std::string& flag);

}  // namespace fmea::cli
