// `fmeanet headroom`: the semantic headroom of a world for a prior (fmea/env/headroom.hpp),
// oracle-risk planning with the prior vs with the truth, both scored under the truth. No LibTorch.
#include "commands.hpp"
#include "values.hpp"

#include "fmea/env/config.hpp"
#include "fmea/env/headroom.hpp"
#include "fmea/env/map.hpp"
#include "fmea/env/scripted.hpp"
#include "fmea/semantics/json_io.hpp"
#include "fmea/semantics/progress.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <iostream>
#include <limits>
#include <memory>

namespace fmea::cli {
namespace {

using namespace fmea::env;

struct HeadroomArgs {
  std::string prior;
  std::string truth;
  std::string config;
  std::string layout;
  std::string doorway_causes;
  std::string density;
  static constexpr int kUnset = std::numeric_limits<int>::min();
  int width = kUnset, height = kUnset, agents = kUnset, t_max = kUnset;
  int maps = 20;
  int episodes_per_map = 1;
  double lambda = kDefaultRiskLambda;
  std::string crossing_cost = "dwell";
  std::uint64_t seed = 2024;
  std::string out;
  bool quiet = false;
};

void run_headroom(const HeadroomArgs& a, bool maps_given) {
  refuse_outputs_over_inputs({{a.out, "--out"}},
                             {{a.config, "--config"}, {a.prior, "--prior"}, {a.truth, "--truth"}});
  refuse_non_regular_output(a.out, "--out");
  const CrossingCost crossing_cost =
      parse_flag("--crossing-cost", [&] { return parse_crossing_cost(a.crossing_cost); });
  EnvConfig config = a.config.empty() ? EnvConfig{} : load_env_config(a.config);
  if (!a.truth.empty()) {
    config.truth = semantics::tables_from_graph(semantics::load_graph_or_preset(a.truth));
  }
  const semantics::Tables prior =
      semantics::tables_from_graph(semantics::load_graph_or_preset(a.prior));
  if (a.width != HeadroomArgs::kUnset) config.width = a.width;
  if (a.height != HeadroomArgs::kUnset) config.height = a.height;
  if (a.agents != HeadroomArgs::kUnset) config.num_agents = a.agents;
  if (a.t_max != HeadroomArgs::kUnset) config.t_max = a.t_max;
  if (!a.density.empty()) {
    config.density = parse_flag("--density", [&] { return parse_density(a.density); });
  }
  if (!a.layout.empty()) {
    config.layout = parse_flag("--layout", [&] { return parse_map_layout(a.layout); });
  }
  if (!a.doorway_causes.empty()) {
    if (config.layout != MapLayout::kRooms) {
      throw CliError("--doorway-causes applies to the rooms layout (--layout rooms)");
    }
    if (a.doorway_causes == "random") {
      config.rooms.doorway_pairs.clear();
    } else if (a.doorway_causes == "mismatch") {
      config.rooms.doorway_pairs =
          mismatched_cause_pairs(crossing_prices(config, config.truth, crossing_cost),
                                 crossing_prices(config, prior, crossing_cost));
      if (config.rooms.doorway_pairs.empty()) {
        throw CliError("--doorway-causes mismatch: " + a.prior +
                       " ranks no two causes the wrong way relative to the truth");
      }
    } else {
      throw CliError("--doorway-causes: '" + a.doorway_causes + "', expected random or mismatch");
    }
  }
  if (config.maps) {
    if (maps_given) {
      if (a.maps > config.maps->size()) {
        throw CliError("--maps = " + std::to_string(a.maps) + ", but the config's map set holds " +
                       std::to_string(config.maps->size()));
      }
      auto first = std::make_shared<MapSet>(*config.maps);
      first->maps.resize(static_cast<std::size_t>(a.maps));
      config.maps = first;
    }
  } else {
    config.num_maps = a.maps;
  }
  std::string error;
  if (!config.is_valid(&error)) throw CliError("invalid settings: " + error);

  HeadroomOptions options;
  options.lambda = a.lambda;
  options.episodes_per_map = a.episodes_per_map;
  options.seed = a.seed;
  options.crossing_cost = crossing_cost;
  if (!options.is_valid(&error)) throw CliError(error);
  semantics::ProgressLine progress(std::cerr, "headroom", "episodes");
  if (!a.quiet) options.progress = progress.callback();
  const HeadroomReport report = measure_headroom(config, prior, options);
  if (!a.quiet) std::cout << format_headroom(report);
  if (!a.out.empty()) {
    semantics::write_file_atomic(a.out, headroom_to_json(report).dump(2) + "\n");
    if (!a.quiet) std::cout << "wrote " << a.out << "\n";
  }
}

}  // namespace

void register_headroom_command(CLI::App& app) {
  auto args = std::make_shared<HeadroomArgs>();
  auto* cmd = app.add_subcommand(
      "headroom",
      "Semantic headroom: oracle-risk planning with a prior vs the truth, scored under the truth");
  cmd->add_option("--prior", args->prior, "the prior FMEA graph (preset or file)")->required();
  cmd->add_option("--truth", args->truth,
                  "the world's true FMEA graph (preset or file; default the config's, paper-true)");
  cmd->add_option("--config", args->config, "env config JSON (docs/formats.md); flags override it");
  cmd->add_option("--layout", args->layout, "map layout: regions or rooms");
  cmd->add_option("--doorway-causes", args->doorway_causes,
                  "rooms: random (distinct causes per segment) or mismatch (pairs of causes the "
                  "prior ranks the wrong way relative to the truth, by --crossing-cost)");
  cmd->add_option("--density", args->density, "regions: low, medium, high or a fraction");
  cmd->add_option("--width", args->width, "grid width")->check(integer_in(1, 4096));
  cmd->add_option("--height", args->height, "grid height")->check(integer_in(1, 4096));
  cmd->add_option("--agents", args->agents, "number of agents")->check(integer_in(1, 255));
  cmd->add_option("--t-max", args->t_max, "episode step limit")
      ->check(integer_in(1, std::numeric_limits<int>::max()));
  auto* maps = cmd->add_option("--maps", args->maps, "number of maps (the first M of the set)")
                   ->check(integer_in(1, 100000))
                   ->capture_default_str();
  cmd->add_option("--episodes-per-map", args->episodes_per_map, "episodes on each map")
      ->check(integer_in(1, 100000))
      ->capture_default_str();
  cmd->add_option("--lambda", args->lambda, "oracle-risk's steps of detour per unit of w_k")
      ->check(finite_number())
      ->capture_default_str();
  cmd->add_option("--crossing-cost", args->crossing_cost,
                  "how oracle-risk prices a hazard entry: dwell (w_k x the steps its delays are "
                  "expected to keep an agent there) or step (w_k, as fmeanet eval plays it)")
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "episode seed (as fmeanet eval's)")
      ->check(unsigned_in(0, UINT64_MAX))
      ->capture_default_str();
  cmd->add_option("--out", args->out, "write the report as JSON");
  cmd->add_flag("--quiet", args->quiet, "no terminal output");
  cmd->callback([args, maps] { run_headroom(*args, maps->count() > 0); });
}

}  // namespace fmea::cli
