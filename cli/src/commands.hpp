// Each group of subcommands registers itself on the top-level app. A command's callback throws
// CliError (or any std::exception) to fail; main() prints it to stderr and exits non-zero.
#pragma once

#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>

namespace fmea::cli {

class CliError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void register_graph_commands(CLI::App& app);
void register_demo_command(CLI::App& app);

}  // namespace fmea::cli
