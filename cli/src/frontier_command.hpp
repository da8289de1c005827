// Commands of fmeanet-learn kept in files of their own (cli/src/<command>_command.cpp).
#pragma once

#include <CLI/CLI.hpp>

namespace fmea::cli {

// `fmeanet frontier` (cli/src/frontier_command.cpp).
void register_frontier_command(CLI::App& app);

}  // namespace fmea::cli
