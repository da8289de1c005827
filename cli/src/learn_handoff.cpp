// train / eval / reproduce / demo need LibTorch; `fmeanet` hands them to `fmeanet-learn` beside it
// (git-style), so every other command starts without loading LibTorch.
#include "commands.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string_view>
#include <vector>

namespace fmea::cli {
namespace {

constexpr std::string_view kLearnCommands[] = {
    "train", "eval", "reproduce", "curves", "demo", "deployment-figure", "policy-headroom",
    "frontier", "export-torchscript"};

// `render --checkpoint DIR` draws a trained policy's episode, which needs LibTorch.
bool is_learn_command(int argc, char** argv) {
  const std::string_view name = argv[1];
  for (auto c : kLearnCommands) {
    if (c == name) return true;
  }
  if (name != "render") return false;
  for (int i = 2; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "--checkpoint" || arg.starts_with("--checkpoint=")) return true;
  }
  return false;
}

}  // namespace

void register_learn_commands(CLI::App& app) {
  // Listed for --help; the arguments are parsed by fmeanet-learn.
  app.add_subcommand("train", "Train a policy (runs fmeanet-learn train; see fmeanet train --help)")
      ->prefix_command();
  app.add_subcommand("eval",
                     "Evaluate a checkpoint or a reference policy on a suite (fmeanet-learn)")
      ->prefix_command();
  app.add_subcommand("reproduce", "Reproduce the paper's tables and figures (fmeanet-learn)")
      ->prefix_command();
  app.add_subcommand("curves", "Learning curves of several methods with the reference planners "
                               "(fmeanet-learn)")
      ->prefix_command();
  app.add_subcommand("deployment-figure",
                     "Table error and true risk against the deployment round (fmeanet-learn)")
      ->prefix_command();
  app.add_subcommand("policy-headroom",
                     "A trained policy's semantic headroom: its network plays the same episodes "
                     "with the truth and with a prior as its tables (fmeanet-learn)")
      ->prefix_command();
  app.add_subcommand("frontier",
                     "The planners' frontier (coverage against true risk as the worth of a "
                     "covered cell is swept) and policies' coverage gap at equal risk "
                     "(fmeanet-learn)")
      ->prefix_command();
  app.add_subcommand("export-torchscript",
                     "Write a checkpoint's actor as TorchScript for torch.jit.load (fmeanet-learn)")
      ->prefix_command();
  app.add_subcommand("demo", "The main demonstration: FMEA-Net vs Static-FMEA under prior "
                             "mismatch (fmeanet-learn demo)")
      ->prefix_command();
}

int hand_off_learn_command(int argc, char** argv) {
  if (argc < 2 || !is_learn_command(argc, argv)) return -1;
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const auto learn = (ec ? std::filesystem::path(argv[0]) : self).parent_path() / "fmeanet-learn";
  if (!std::filesystem::exists(learn)) {
    std::cerr << "fmeanet: error: '" << argv[1] << "' needs " << learn.string()
              << ", which is not there (built with -DFMEA_BUILD_POLICY=OFF?)\n";
    return 1;
  }
  std::vector<char*> args;
  std::string program = learn.string();
  args.push_back(program.data());
  for (int i = 1; i < argc; ++i) args.push_back(argv[i]);
  args.push_back(nullptr);
  ::execv(program.c_str(), args.data());
  std::cerr << "fmeanet: error: cannot run " << program << ": " << std::strerror(errno) << "\n";
  return 1;
}

}  // namespace fmea::cli
