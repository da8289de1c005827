// Watching a trained policy: `fmeanet render --checkpoint DIR` (handed here by the front end)
// and `fmeanet eval --record DIR` play episodes of a suite with the checkpoint's network
// (policy::NetworkPolicy) and draw them: the last frame as an image, every frame as an animated
// GIF or an HTML page (env/recording.hpp).
#include "learn_commands.hpp"
#include "values.hpp"

#include "fmea/env/recording.hpp"
#include "fmea/env/render.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/policy/evaluate.hpp"
#include "fmea/policy/trainer.hpp"
#include "fmea/semantics/json_io.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

namespace fmea::cli {

env::EpisodeRecording record_policy_episode(policy::Trainer& trainer,
                                            const std::string& checkpoint,
                                            const semantics::Tables& tables,
                                            const std::string& tables_source,
                                            const policy::EvalOptions& options, int episode) {
  const policy::TrainConfig& config = trainer.config();
  const env::EnvConfig world = policy::suite_env_config(config, options);
  policy::NetworkPolicy player(trainer.network(), config, tables, policy::action_seed(options),
                               options.greedy);
  // The checkpoint by its run folder's name (".../fmea-net-seed2/checkpoint"), not its whole path.
  const std::filesystem::path folder = std::filesystem::path(checkpoint).lexically_normal();
  const std::string name = folder.filename().empty() ? folder.parent_path().filename().string()
                                                     : folder.filename().string();
  const std::string run = folder.filename().empty()
                              ? folder.parent_path().parent_path().filename().string()
                              : folder.parent_path().filename().string();
  std::ostringstream title;
  title << config.method << " (" << (run.empty() ? name : run + "/" + name);
  if (!tables_source.empty()) title << ", tables " << tables_source;
  title << "), " << options.suite << " episode " << episode;
  env::EpisodeRecorder recorder(title.str());
  env::run_reference_episode(world, options.seed, episode, player,
                             [&](const env::CoverageWorld& w, int) { recorder.record(w); });
  return recorder.recording();
}

std::string recording_summary(const env::EpisodeRecording& r) {
  const env::EpisodeFrame& last = r.frames.back();
  int failures = 0;
  for (const env::EpisodeFrame& f : r.frames) failures += static_cast<int>(f.failures.size());
  std::ostringstream o;
  o << std::fixed << std::setprecision(1) << "t = " << last.t << ": coverage "
    << 100.0 * last.safe_coverage << "%, " << last.violations << " violations, " << failures
    << (failures == 1 ? " failure" : " failures") << ", true J_risk " << std::setprecision(3) << last.j_risk;
  return o.str();
}

namespace {

struct RenderPolicyArgs {
  std::string checkpoint;
  policy::EvalOptions options;
  int episode = 0;
  std::string tables;  // empty: the checkpoint's
  std::string out;
  std::string animation;
  double fps = 4.0;
  int cell_size = 20;
  int caption_lines = 3;
  bool no_legend = false;
  bool color = false;
  bool quiet = false;
};

void run_render_policy(const RenderPolicyArgs& a) {
  refuse_outputs_over_inputs({{a.out, "--out"}, {a.animation, "--animation"}},
                             {{a.checkpoint, "--checkpoint", /*folder=*/true},
                              {a.tables, "--tables"}});
  refuse_non_regular_output(a.out, "--out");
  refuse_non_regular_output(a.animation, "--animation");
  env::AnimationOptions animation;
  animation.fps = a.fps;
  animation.caption_lines = a.caption_lines;
  animation.render.cell_size = a.cell_size;
  animation.render.legend = !a.no_legend;
  if (std::string error; !animation.is_valid(&error)) {
    throw std::invalid_argument("--fps/--cell-size/--caption-lines: " + error);
  }
  if (std::string error; !a.options.is_valid(&error)) throw std::invalid_argument(error);
  auto trainer = policy::Trainer::resume(a.checkpoint);
  const semantics::Tables tables =
      a.tables.empty() ? trainer->semantics().current()
                       : semantics::tables_from_graph(semantics::load_graph_or_preset(a.tables));
  const env::EpisodeRecording r = record_policy_episode(
      *trainer, a.checkpoint, tables, a.tables, a.options, a.episode);
  const env::Scene last = env::frame_scene(r, r.frames.size() - 1, 0);
  if (!a.out.empty()) env::render_image(last, a.out, animation.render);
  if (!a.animation.empty()) env::write_animation(r, a.animation, animation);
  if (a.quiet) return;
  std::cout << env::render_ascii(last, a.color && isatty(fileno(stdout)));
  std::cout << recording_summary(r) << "\n";
  if (!a.out.empty()) std::cout << "wrote " << a.out << "\n";
  if (!a.animation.empty()) {
    std::cout << "wrote " << a.animation << " (" << r.frames.size() << " frames)\n";
  }
}

}  // namespace

void register_render_policy_command(CLI::App& app) {
  auto args = std::make_shared<RenderPolicyArgs>();
  auto* cmd = app.add_subcommand(
      "render", "Draw a trained policy's episode: the trails as an image, every step as an "
                "animated GIF or an HTML page (fmeanet render --checkpoint DIR)");
  cmd->add_option("--checkpoint", args->checkpoint, "checkpoint folder")->required();
  cmd->add_option("--suite", args->options.suite, "ID, UM, PM or SN: whose maps and noise")
      ->capture_default_str();
  cmd->add_option("--split", args->options.heldout_split, "UM: held-out map set")
      ->capture_default_str();
  cmd->add_option("--episode", args->episode,
                  "which episode of the suite (map EPISODE mod maps; as fmeanet eval numbers "
                  "them)")
      ->check(integer_in(0, 1 << 20))
      ->capture_default_str();
  cmd->add_option("--seed", args->options.seed, "episode seeds (as fmeanet eval's)")
      ->capture_default_str();
  cmd->add_flag("--greedy", args->options.greedy, "argmax actions instead of sampling");
  cmd->add_option("--tables", args->tables,
                  "the safety context the network reads, fixed for the episode (preset or "
                  "file; default the tables the checkpoint ended training with)");
  cmd->add_option("--out", args->out, "image of the last step: .png, .svg or .pdf");
  cmd->add_option("--animation", args->animation,
                  "every step: .gif (animated) or .html (a page with a slider and every "
                  "failure's cause, mode and effect)");
  cmd->add_option("--fps", args->fps, "frames per second (0.5..60)")->capture_default_str();
  cmd->add_option("--cell-size", args->cell_size, "pixels per cell")->capture_default_str();
  cmd->add_option("--caption-lines", args->caption_lines,
                  "failures listed under the map per frame (0..20)")
      ->capture_default_str();
  cmd->add_flag("--no-legend", args->no_legend, "leave out the legend");
  cmd->add_flag("--color", args->color, "ANSI colours in the terminal picture");
  cmd->add_flag("--quiet", args->quiet, "no terminal output");
  cmd->footer("The episode is the one fmeanet eval plays on the same suite, map and seed, but "
              "sampled one world at a time and with the tables fixed (nothing calibrates), so "
              "its actions and numbers may differ from the evaluation's.");
  cmd->callback([args] { run_render_policy(*args); });
}

}  // namespace fmea::cli
