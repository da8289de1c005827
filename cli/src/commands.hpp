// Each group of subcommands registers itself on the top-level app. A command's callback throws
// CliError (or any std::exception) to fail; main() prints it to stderr and exits non-zero.
#pragma once

#include "fmea/semantics/worksheet.hpp"

#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>

namespace fmea::cli {

class CliError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// parse(), with its std::invalid_argument turned into CliError("<flag>: <message>").
template <typename F>
auto parse_flag(const std::string& flag, F&& parse) -> decltype(parse()) {
  try {
    return parse();
  } catch (const std::invalid_argument& e) {
    throw CliError(flag + ": " + e.what());
  }
}

void register_graph_commands(CLI::App& app);
// calibrate, simulate-events (cli/src/calibrate_command.cpp).
void register_calibrate_commands(CLI::App& app);
void register_render_command(CLI::App& app);
// headroom (cli/src/headroom_command.cpp).
void register_headroom_command(CLI::App& app);
// worksheet import/export (cli/src/worksheet_command.cpp).
void register_worksheet_commands(CLI::App& app);
// report (cli/src/report_command.cpp): the HTML report of a calibration.
void register_report_command(CLI::App& app);
// train/eval/reproduce/demo: listed in --help, run by fmeanet-learn.
void register_learn_commands(CLI::App& app);
// If argv names a learn command, replaces this process with fmeanet-learn (returns only on
// failure, with the exit code); returns -1 for any other command.
int hand_off_learn_command(int argc, char** argv);

// The rating scales file at `path` (--scales), or the shipped default for "".
semantics::RatingScales load_scales_or_default(const std::string& path);

}  // namespace fmea::cli

