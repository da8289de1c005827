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

namespace fmea::cli {

// A finite decimal number, the whole value ("1abc", "nan", "inf", "" refused).
CLI::Validator finite_number();
// A decimal integer within [min, max] (no sign for min >= 0, no base prefix, no spaces).
CLI::Validator integer_in(std::int64_t min, std::int64_t max);
// The same for unsigned options up to 2^64 - 1.
CLI::Validator unsigned_in(std::uint64_t min, std::uint64_t max);

// Throws CliError when `out` names the same file as `in` (also through another spelling or a
// link), so that an output never overwrites an input. Empty paths are ignored.
void refuse_same_file(const std::string& out, const std::string& out_flag, const std::string& in,
                      const std::string& in_flag);

// Throws CliError when the folder `out` is `folder` or lies inside it (through another spelling
// or a link), so that no output is written into an input folder (a checkpoint). Empty paths are
// ignored.
void refuse_output_inside(const std::string& out, const std::string& out_flag,
                          const std::string& folder, const std::string& folder_flag);

// Throws CliError when `path` exists and is not a regular file (a folder, a device): checked
// before any work, so that a long run does not end in "cannot replace". Empty paths are ignored.
void refuse_non_regular_output(const std::string& path, const std::string& flag);

}  // namespace fmea::cli
