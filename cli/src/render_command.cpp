// `fmeanet render`: a map with hazards coloured by severity, the agents and their trails after a
// scripted rollout, to PNG/SVG/PDF (Fig. 1 of the paper) and as ASCII on the terminal, and the
// rollout step by step as an animated GIF or an HTML page (--animation). With --checkpoint a
// trained policy plays instead: that is `fmeanet-learn render` (render_policy_command.cpp).
#include "commands.hpp"
#include "values.hpp"

#include "fmea/env/config.hpp"
#include "fmea/env/map.hpp"
#include "fmea/env/recording.hpp"
#include "fmea/env/render.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/env/world.hpp"
#include "fmea/semantics/events.hpp"
#include "fmea/semantics/json_io.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>

namespace fmea::cli {
namespace {

using namespace fmea::env;

struct RenderArgs {
  std::string config;
  std::uint64_t map_seed = kTrainingSeedBase;
  std::string density = "medium";
  std::string layout;
  // kUnset: keep the config's value.
  static constexpr int kUnset = std::numeric_limits<int>::min();
  int width = kUnset, height = kUnset, agents = kUnset;
  std::string map_file;
  int map_index = 0;
  std::string truth;
  std::string policy = "greedy";
  int steps = 0;
  std::uint64_t seed = 0;
  std::string out;
  std::string animation;
  double fps = 4.0;
  std::string save_map;
  std::string events;
  std::string title;
  int cell_size = 28;
  bool no_legend = false;
  bool color = false;
  bool quiet = false;
};

void run_render(const RenderArgs& a, bool density_given) {
  refuse_outputs_over_inputs(
      {{a.out, "--out"}, {a.animation, "--animation"}, {a.save_map, "--save-map"},
       {a.events, "--events"}},
      {{a.config, "--config"}, {a.map_file, "--map"}, {a.truth, "--truth"}});
  for (const auto& [out, out_flag] :
       {std::pair{a.out, "--out"}, std::pair{a.animation, "--animation"},
        std::pair{a.save_map, "--save-map"}, std::pair{a.events, "--events"}}) {
    refuse_non_regular_output(out, out_flag);
  }
  env::AnimationOptions animation;
  animation.fps = a.fps;
  animation.render.cell_size = a.cell_size;
  animation.render.legend = !a.no_legend;
  if (std::string error; !animation.is_valid(&error)) throw CliError("--fps/--cell-size: " + error);
  EnvConfig config = a.config.empty() ? EnvConfig{} : load_env_config(a.config);
  if (a.width != RenderArgs::kUnset) config.width = a.width;
  if (a.height != RenderArgs::kUnset) config.height = a.height;
  if (a.agents != RenderArgs::kUnset) config.num_agents = a.agents;
  if (!a.truth.empty()) {
    config.truth = semantics::tables_from_graph(semantics::load_graph_or_preset(a.truth));
  }
  if (density_given || a.config.empty()) {
    config.density = parse_flag("--density", [&] { return parse_density(a.density); });
  }
  if (!a.layout.empty()) {
    config.layout = parse_flag("--layout", [&] { return parse_map_layout(a.layout); });
  }
  if (a.steps < 0) throw CliError("--steps = " + std::to_string(a.steps) + ", expected >= 0");

  Map map;
  std::string origin;
  if (!a.map_file.empty()) {
    const MapSet set = load_map_set(a.map_file);
    if (a.map_index < 0 || a.map_index >= set.size()) {
      throw CliError("--map-index = " + std::to_string(a.map_index) + ", but " + a.map_file +
                     " holds " + std::to_string(set.size()) + " map(s)");
    }
    map = set[a.map_index];
    config.width = map.width;
    config.height = map.height;
    origin = a.map_file + "[" + std::to_string(a.map_index) + "]";
  } else {
    config.r_obs = std::min(config.r_obs, (std::min(config.width, config.height) - 1) / 2);
    std::string error;
    if (!config.is_valid(&error)) throw CliError("invalid settings: " + error);
    map = generate_map(map_spec(config), a.map_seed);
    std::ostringstream o;
    o << "map seed " << a.map_seed << ", ";
    if (config.layout == MapLayout::kRooms) {
      o << "rooms layout";
    } else {
      o << density_name(config.density) << " density";
    }
    origin = o.str();
  }
  // Rendering never shows the agents' views, so a map smaller than the view is fine here.
  config.r_obs = std::min(config.r_obs, (std::min(config.width, config.height) - 1) / 2);
  auto set = std::make_shared<MapSet>();
  set->name = origin;
  set->maps.push_back(map);
  config.maps = set;
  std::string error;
  if (!config.is_valid(&error)) throw CliError("invalid settings: " + error);
  if (!a.save_map.empty()) {
    save_map_set(*set, a.save_map, &config.truth.schema);
    if (!a.quiet) std::cout << "wrote " << a.save_map << "\n";
  }

  CoverageWorld world(config);
  world.reset(a.seed);
  TrailRecorder trails;
  trails.record(world);
  std::ostringstream who;
  who << origin << ", " << a.policy << " policy";
  EpisodeRecorder recorder(a.title.empty() ? who.str() : a.title);
  recorder.record(world);
  std::vector<semantics::Event> events;
  std::vector<int> actions(static_cast<std::size_t>(config.num_agents));
  if (a.policy != "none") {
    RandomPolicy random(a.seed + 1);
    std::unique_ptr<ScriptedPolicy> reference;
    if (a.policy != "random") {
      ReferenceOptions o;
      try {
        o.policy = parse_reference_policy(a.policy == "greedy" ? "oracle-safe" : a.policy);
      } catch (const std::invalid_argument&) {
        throw CliError("--policy: '" + a.policy + "', expected greedy (= oracle-safe), "
                       "oracle-risk, local-greedy, random or none");
      }
      o.seed = a.seed + 1;
      reference = make_reference_policy(config, o);
      reference->begin_episode(world, a.seed);
    }
    const int limit = a.steps > 0 ? a.steps : config.t_max;
    while (!world.done() && world.t() < limit) {
      if (reference) {
        reference->act(world, actions);
      } else {
        random.act(actions);
      }
      const WorldStep& step = world.step(actions);
      events.insert(events.end(), step.events.begin(), step.events.end());
      trails.record(world);
      recorder.record(world);
    }
  }
  if (!a.events.empty()) {
    semantics::save_event_log(a.events, config.truth.schema, events);
    if (!a.quiet) std::cout << "wrote " << events.size() << " diagnostic events to " << a.events << "\n";
  }

  Scene scene = make_scene(world);
  scene.trails = trails.trails();
  const EpisodeStats& s = world.stats();
  std::ostringstream summary;
  summary << std::fixed << std::setprecision(1) << config.width << "x" << config.height << ", "
          << origin << ", N=" << config.num_agents << ", " << a.policy << " policy, t=" << s.length
          << ": C_safe " << 100.0 * s.safe_coverage << "%, V " << s.violations
          << std::setprecision(3) << ", J_risk " << s.j_risk;
  scene.title = a.title.empty() ? summary.str() : a.title;

  if (!a.out.empty()) {
    RenderOptions options;
    options.cell_size = a.cell_size;
    options.legend = !a.no_legend;
    render_image(scene, a.out, options);
  }
  if (!a.animation.empty()) write_animation(recorder.recording(), a.animation, animation);
  if (!a.quiet) {
    const bool color = a.color && isatty(fileno(stdout));
    std::cout << render_ascii(scene, color);
    if (!a.out.empty()) std::cout << "wrote " << a.out << "\n";
    if (!a.animation.empty()) {
      std::cout << "wrote " << a.animation << " (" << recorder.recording().frames.size()
                << " frames)\n";
    }
  }
}

}  // namespace

void register_render_command(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  auto* cmd = app.add_subcommand(
      "render", "Draw a map, its hazards by severity and the agents' trails (PNG/SVG/PDF, ASCII)");
  cmd->add_option("--config", args->config, "env config JSON (docs/formats.md); flags override it");
  auto* seed = cmd->add_option("--map-seed", args->map_seed, "generator seed of the map")
                   ->check(unsigned_in(0, UINT64_MAX))
                   ->capture_default_str();
  auto* density = cmd->add_option("--density", args->density,
                                  "hazard density: low (0.10), medium (0.20), high (0.30) or a "
                                  "fraction")
                      ->capture_default_str();
  // Integers are checked as text (no hex, exponent or trailing characters); the ranges of the
  // world itself (width x height <= 4096 x 4096, ...) are checked by EnvConfig::is_valid.
  // INT_MIN is left out: it marks an option not given.
  const auto int_value = integer_in(std::numeric_limits<int>::min() + 1,
                                    std::numeric_limits<int>::max());
  cmd->add_option("--layout", args->layout,
                  "map layout: regions (default) or rooms (the config's rooms settings)");
  cmd->add_option("--width", args->width, "grid width (default 20)")->check(int_value);
  cmd->add_option("--height", args->height, "grid height (default 20)")->check(int_value);
  cmd->add_option("--agents", args->agents, "number of agents (default 5)")->check(int_value);
  auto* map = cmd->add_option("--map", args->map_file, "read the map from a map or map-set JSON");
  cmd->add_option("--map-index", args->map_index, "which map of --map")
      ->check(integer_in(0, std::numeric_limits<int>::max()))
      ->capture_default_str();
  map->excludes(seed);
  cmd->add_option("--truth", args->truth,
                  "true FMEA graph (preset or file) for severities and effects (default "
                  "paper-true)");
  cmd->add_option("--policy", args->policy,
                  "who moves the agents: greedy (= oracle-safe), oracle-risk, local-greedy, "
                  "random or none")
      ->capture_default_str();
  cmd->add_option("--steps", args->steps, "stop after this many steps (0: until the episode ends)")
      ->check(int_value)
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "episode seed (start cells, failures, random policy)")
      ->check(unsigned_in(0, UINT64_MAX))
      ->capture_default_str();
  cmd->add_option("--out", args->out, "image file: .png, .svg or .pdf");
  cmd->add_option("--animation", args->animation,
                  "the rollout step by step: .gif (animated) or .html (a page with a slider and "
                  "every failure's cause, mode and effect)");
  cmd->add_option("--fps", args->fps, "frames per second of --animation (0.5..60)")
      ->capture_default_str();
  cmd->add_option("--save-map", args->save_map, "also write the map as JSON");
  cmd->add_option("--events", args->events, "write the rollout's diagnostic events (JSONL)");
  cmd->add_option("--title", args->title, "title of the image (default: a summary)");
  cmd->add_option("--cell-size", args->cell_size, "pixels per cell")
      ->check(int_value)
      ->capture_default_str();
  cmd->add_flag("--no-legend", args->no_legend, "leave out the legend");
  cmd->add_flag("--color", args->color, "ANSI colours in the terminal picture");
  cmd->add_flag("--quiet", args->quiet, "no terminal output");
  cmd->footer("A trained policy's episode: fmeanet render --checkpoint DIR [--suite S] "
              "[--episode E] --out PNG --animation GIF|HTML (fmeanet-learn; see "
              "fmeanet render --checkpoint DIR --help)");
  cmd->callback([args, density] { run_render(*args, density->count() > 0); });
}

}  // namespace fmea::cli
