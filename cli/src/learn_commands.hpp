// Commands of fmeanet-learn kept in files of their own (cli/src/<command>_command.cpp).
#pragma once

#include "fmea/env/recording.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/semantics/tables.hpp"

#include <CLI/CLI.hpp>

#include <string>

namespace fmea::policy {
class Trainer;
}

namespace fmea::cli {

// `fmeanet frontier` (cli/src/frontier_command.cpp).
void register_frontier_command(CLI::App& app);

// `fmeanet render --checkpoint DIR` (cli/src/record_command.cpp).
void register_render_policy_command(CLI::App& app);
// Episode `episode` of the suite of `options` played by the trainer's network with `tables` as
// its fixed safety context (policy::NetworkPolicy), recorded step by step; the title names the
// method, the checkpoint's run folder, `tables_source` (when not empty: tables other than the
// checkpoint's) and the episode. Shared by render and eval --record.
env::EpisodeRecording record_policy_episode(policy::Trainer& trainer,
                                            const std::string& checkpoint,
                                            const semantics::Tables& tables,
                                            const std::string& tables_source,
                                            const policy::EvalOptions& options, int episode);
// "t = 57: coverage 81.2%, 3 violations, 2 failures, true J_risk 1.250".
std::string recording_summary(const env::EpisodeRecording& recording);

}  // namespace fmea::cli
