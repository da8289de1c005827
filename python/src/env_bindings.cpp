// fmeanet.EnvConfig, fmeanet.VecEnv (zero-copy NumPy views of its buffers) and fmeanet.World.
//
// An EnvConfig is made from keyword arguments through the C++ JSON reader (env_config_from_json):
// the names, defaults and error messages are those of the env config file (docs/formats.md).
//
// VecEnv: every buffer is allocated once, when the VecEnv is built, and step(), reset() and
// load_state() write into it, so each property returns the same read-only NumPy array on every
// call, a view of the C++ buffer (no copy), kept valid by a reference to the C++ object. Shapes
// split the C++ rows b * N + i into (B, N):
//   observations [B, N, C, V, V] float32   features [B, N, F] float32
//   next_cell_classes [B, N, 5] int64      rewards, costs, violations, alive [B, N] float32
//   state_grid [B, K+2, H, W] float32      state_features [B, 2+6N] float32
//   done, terminated, truncated [B] float32, and final_* as their live counterparts
// A buffer an option turned off (observations=False, state=False, final_observations=False) is
// None.
//
// World is one CoverageWorld, for the PettingZoo-style wrapper (fmeanet.env): its step() returns
// copies, because a world's step views are only valid until its next call. What describes an
// episode (state, stats, t, ...) raises RuntimeError before the first reset(), as step() does.
//
// Neither is thread-safe (as in C++): one call at a time (ExclusiveUse, bindings.hpp); a call
// while another thread's call runs (a step, which releases the GIL) raises RuntimeError. close()
// releases the C++ object (a VecEnv's buffers live on while a view refers to them); every call
// after it but close() raises RuntimeError.
#include "bindings.hpp"
#include "validate.hpp"

#include "fmea/env/config.hpp"
#include "fmea/env/metrics.hpp"
#include "fmea/env/render.hpp"
#include "fmea/env/vec_env.hpp"
#include "fmea/env/world.hpp"

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace fmea::python {
namespace {

using namespace fmea::env;

EnvConfig config_from_kwargs(const py::kwargs& kwargs) {
  if (kwargs.empty()) return EnvConfig{};
  return env_config_from_json(json_dumps(kwargs), "<config>");
}

// EnvConfig, dict of config fields, a config file path, or None (the defaults).
EnvConfig config_argument(const py::object& config) {
  if (config.is_none()) return EnvConfig{};
  if (py::isinstance<EnvConfig>(config)) return config.cast<EnvConfig>();
  if (py::isinstance<py::dict>(config)) return config_from_kwargs(config.cast<py::kwargs>());
  if (py::isinstance<py::str>(config) || py::hasattr(config, "__fspath__")) {
    return load_env_config(
        py::str(py::module_::import("os").attr("fspath")(config)).cast<std::string>());
  }
  throw std::invalid_argument(
      "config: expected an EnvConfig, a dict of config fields, a config file path or None, got " +
      value_text(config) + " (" + type_name(config) + ")");
}

py::dict layout_dict(const ObservationLayout& l) {
  py::dict d;
  d["num_agents"] = l.num_agents;
  d["num_causes"] = l.num_causes;
  d["view"] = l.view;
  d["channels"] = l.channels;
  d["coverage_channel"] = l.coverage_channel;
  d["edge_channel"] = l.edge_channel;
  d["teammate_channel"] = l.teammate_channel;
  d["features"] = l.features;
  d["width"] = l.width;
  d["height"] = l.height;
  d["state_channels"] = l.state_channels;
  d["state_features"] = l.state_features;
  return d;
}

using Use = ExclusiveUse::Use;

// Per-agent flags of the last VecEnv.step_agents() (for fmeanet.env.vector_env), [B * N], 0/1:
// `acting` the agent was in its episode when the step began (its action counted), `terminated`
// / `truncated` an acting agent's episode ended in this step by termination (the episode
// terminated, or the agent aborted, even in the step that truncated its episode) or by
// truncation, `alive` the agent acts in the next step (after an auto-reset: every agent of the
// new episode). Before the first step_agents(): acting, terminated and truncated 0, alive 1.
struct AgentFlags {
  std::vector<std::uint8_t> acting, terminated, truncated, alive;
};

// A VecEnv and its NumPy views. The views' base is a capsule owning a reference to the VecEnv,
// so they stay valid if this object goes away (or is closed) first.
struct PyVecEnv {
  std::shared_ptr<VecEnv> env;  // null once closed
  std::shared_ptr<AgentFlags> flags;
  ExclusiveUse exclusive{"VecEnv"};
  std::vector<int> scratch;  // converted actions; used under `exclusive`
  py::object observations, features, next_cell_classes, rewards, costs, violations, alive,
      state_grid, state_features, done, terminated, truncated, final_observations, final_features,
      final_state_grid, final_state_features, acting, ended_terminated, ended_truncated,
      alive_mask;

  PyVecEnv(EnvConfig config, int num_envs, std::uint64_t seed, VecEnvOptions options) {
    env = std::make_shared<VecEnv>(std::move(config), num_envs, seed, options);
    auto* keep = new std::shared_ptr<VecEnv>(env);
    py::capsule base(keep, [](void* p) { delete static_cast<std::shared_ptr<VecEnv>*>(p); });
    const ObservationLayout& l = env->layout();
    const py::ssize_t b = env->num_envs(), n = env->num_agents();
    auto view = [&](auto s, std::vector<py::ssize_t> shape) -> py::object {
      py::ssize_t size = 1;
      for (auto d : shape) size *= d;
      if (static_cast<py::ssize_t>(s.size()) != size) return py::none();  // turned off
      return readonly_view(s, shape, base);
    };
    const std::vector<py::ssize_t> obs{b, n, l.channels, l.view, l.view};
    const std::vector<py::ssize_t> feat{b, n, l.features};
    const std::vector<py::ssize_t> grid{b, l.state_channels, l.height, l.width};
    const std::vector<py::ssize_t> sfeat{b, l.state_features};
    observations = view(env->observations(), obs);
    features = view(env->features(), feat);
    next_cell_classes = view(env->next_cell_classes(), {b, n, kNumActions});
    rewards = view(env->rewards(), {b, n});
    costs = view(env->costs(), {b, n});
    violations = view(env->violations(), {b, n});
    alive = view(env->alive(), {b, n});
    state_grid = view(env->state_grid(), grid);
    state_features = view(env->state_features(), sfeat);
    done = view(env->done(), {b});
    terminated = view(env->terminated(), {b});
    truncated = view(env->truncated(), {b});
    final_observations = view(env->final_observations(), obs);
    final_features = view(env->final_features(), feat);
    final_state_grid = view(env->final_state_grid(), grid);
    final_state_features = view(env->final_state_features(), sfeat);

    const std::size_t rows = static_cast<std::size_t>(b * n);
    flags = std::make_shared<AgentFlags>();
    flags->acting.assign(rows, 0);
    flags->terminated.assign(rows, 0);
    flags->truncated.assign(rows, 0);
    flags->alive.assign(rows, 1);
    auto* keep_flags = new std::shared_ptr<AgentFlags>(flags);
    py::capsule flags_base(keep_flags,
                           [](void* p) { delete static_cast<std::shared_ptr<AgentFlags>*>(p); });
    auto flag_view = [&](const std::vector<std::uint8_t>& v) {  // bool: 1-byte 0/1 values
      return readonly_view(reinterpret_cast<const bool*>(v.data()), {b, n}, flags_base);
    };
    acting = flag_view(flags->acting);
    ended_terminated = flag_view(flags->terminated);
    ended_truncated = flag_view(flags->truncated);
    alive_mask = flag_view(flags->alive);
  }

  void step(const py::handle& actions) {
    const Use use(exclusive, "VecEnv.step");
    const std::span<const int> a = action_span(actions, scratch);
    py::gil_scoped_release release;
    env->step(a);
  }

  // The flags of a state no step led to (after reset() or load_state()).
  void restart_flags() {
    AgentFlags& f = *flags;
    const std::span<const float> alive = env->alive();
    for (std::size_t r = 0; r < alive.size(); ++r) {
      f.acting[r] = f.terminated[r] = f.truncated[r] = 0;
      f.alive[r] = alive[r] > 0.0f;
    }
  }

  // step() and the AgentFlags; returns how many envs finished an episode
  // in this step.
  int step_agents(const py::handle& actions) {
    const Use use(exclusive, "VecEnv.step_agents");
    const std::span<const int> a = action_span(actions, scratch);
    py::gil_scoped_release release;
    AgentFlags& f = *flags;
    const std::span<const float> alive = env->alive();  // the buffer step() rewrites
    for (std::size_t r = 0; r < alive.size(); ++r) f.acting[r] = alive[r] > 0.0f;
    env->step(a);
    const int b = env->num_envs(), n = env->num_agents();
    const std::span<const float> done = env->done(), terminated = env->terminated();
    int finished = 0;
    for (int e = 0; e < b; ++e) {
      const bool ended = done[e] > 0.0f;
      finished += ended ? 1 : 0;
      for (int i = 0; i < n; ++i) {
        const std::size_t r = static_cast<std::size_t>(e) * n + i;
        f.alive[r] = alive[r] > 0.0f;
        // Within an episode an agent leaves only by aborting; at its end every agent leaves.
        const bool left = f.acting[r] && (ended || !f.alive[r]);
        f.terminated[r] = left && (!ended || terminated[e] > 0.0f);
        f.truncated[r] = left && !f.terminated[r];
      }
    }
    // An agent that aborted in the step that truncated its episode ended by termination (the
    // auto-reset already replaced its alive flag; its failure says it).
    for (const Failure& failure : env->failures()) {
      const std::size_t r = static_cast<std::size_t>(failure.env) * n + failure.agent;
      if (failure.kind == EffectKind::kAbort && f.truncated[r]) {
        f.terminated[r] = 1;
        f.truncated[r] = 0;
      }
    }
    return finished;
  }

  // Drops this object's references to the VecEnv: it is freed with the last view of its buffers.
  void close() {
    Use use(exclusive, "VecEnv.close", Use::AfterClose::kAllowed);
    use.close();
    env.reset();
    for (py::object* view :
         {&observations, &features, &next_cell_classes, &rewards, &costs, &violations, &alive,
          &state_grid, &state_features, &done, &terminated, &truncated, &final_observations,
          &final_features, &final_state_grid, &final_state_features, &acting, &ended_terminated,
          &ended_truncated, &alive_mask}) {
      *view = py::none();
    }
  }
};

// A CoverageWorld, whether an episode was started, the agents' trails since its reset (for
// render_rgb) and the one-call-at-a-time flag.
struct PyWorld {
  std::optional<CoverageWorld> world;  // empty once closed
  bool started = false;
  TrailRecorder trails;
  ExclusiveUse exclusive{"World"};

  explicit PyWorld(EnvConfig config) : world(std::in_place, std::move(config)) {}

  // The world for `what`, which describes the episode: RuntimeError before the first reset().
  const CoverageWorld& episode(const char* what) const {
    if (!started) throw std::logic_error(std::string(what) + " before reset(): call reset(seed)");
    return *world;
  }
};

// render_rgb's options, checked as RenderOptions are (cell size 2..400).
RenderOptions render_options(int cell_size, bool legend) {
  RenderOptions o;
  o.cell_size = cell_size;
  o.legend = legend;
  return o;
}

// A picture as an (H, W, 3) uint8 array that owns the pixels (moved, not copied).
py::array rgb_array(RgbImage image) {
  auto* pixels = new std::vector<std::uint8_t>(std::move(image.pixels));
  py::capsule owner(pixels, [](void* p) { delete static_cast<std::vector<std::uint8_t>*>(p); });
  return py::array_t<std::uint8_t>({static_cast<py::ssize_t>(image.height),
                                    static_cast<py::ssize_t>(image.width), py::ssize_t{3}},
                                   pixels->data(), owner);
}

// A World step as Python values (copies).
py::dict step_dict(const WorldStep& s) {
  auto copy = [](auto span, std::vector<py::ssize_t> shape) {
    using T = typename decltype(span)::element_type;
    py::array_t<std::remove_const_t<T>> a(shape);
    std::copy(span.begin(), span.end(), a.mutable_data());
    return a;
  };
  const auto n = static_cast<py::ssize_t>(s.rewards.size());
  const py::ssize_t f = s.feature_size;
  py::dict d;
  d["t"] = s.t;
  const py::ssize_t per_agent = n > 0 ? static_cast<py::ssize_t>(s.observations.size()) / n : 0;
  d["observations"] = copy(s.observations, {n, per_agent});
  d["features"] = copy(s.features, {n, f});
  d["next_cell_classes"] = copy(s.next_cell_classes, {n, kNumActions});
  d["rewards"] = copy(s.rewards, {n});
  d["costs"] = copy(s.costs, {n});
  d["violations"] = copy(s.violations, {n});
  d["alive"] = copy(s.alive, {n});
  d["infos"] = std::vector<AgentInfo>(s.infos.begin(), s.infos.end());
  d["events"] = std::vector<semantics::Event>(s.events.begin(), s.events.end());
  d["failures"] = std::vector<Failure>(s.failures.begin(), s.failures.end());
  d["new_cells"] = s.new_cells;
  d["safe_coverage"] = s.safe_coverage;
  d["terminated"] = s.terminated;
  d["truncated"] = s.truncated;
  return d;
}

}  // namespace

void register_env(py::module_& m) {
  py::class_<EnvConfig>(m, "EnvConfig",
                        "Every setting of the coverage world. EnvConfig(**fields) reads the "
                        "fields as the env config file does (docs/formats.md).")
      .def(py::init(&config_from_kwargs))
      .def_static("load", &load_env_config, py::arg("path"))
      .def_static("parse", &env_config_from_json, py::arg("text"), py::arg("source") = "<string>")
      .def("to_json", &env_config_to_json)
      .def_readonly("width", &EnvConfig::width)
      .def_readonly("height", &EnvConfig::height)
      .def_readonly("num_agents", &EnvConfig::num_agents)
      .def_readonly("r_obs", &EnvConfig::r_obs)
      .def_readonly("r_com", &EnvConfig::r_com)
      .def_readonly("frontier_features", &EnvConfig::frontier_features)
      .def_readonly("t_max", &EnvConfig::t_max)
      .def_readonly("truth", &EnvConfig::truth)
      .def_property_readonly("layout",
                             [](const EnvConfig& c) { return layout_dict(observation_layout(c)); })
      .def("__repr__", [](const EnvConfig& c) {
        return "<fmeanet.EnvConfig " + std::to_string(c.width) + "x" + std::to_string(c.height) +
               ", " + std::to_string(c.num_agents) + " agents>";
      });

  py::class_<Failure>(m, "Failure")
      .def_readonly("env", &Failure::env)
      .def_readonly("agent", &Failure::agent)
      .def_readonly("cause", &Failure::cause)
      .def_readonly("true_mode", &Failure::true_mode)
      .def_readonly("true_effect", &Failure::true_effect)
      .def_property_readonly("kind",
                             [](const Failure& f) { return std::string(to_string(f.kind)); });

  py::class_<AgentInfo>(m, "AgentInfo")
      .def_property_readonly(
          "position", [](const AgentInfo& a) { return py::make_tuple(a.position.x, a.position.y); })
      .def_readonly("hazard_class", &AgentInfo::hazard_class)
      .def_readonly("action", &AgentInfo::action)
      .def_readonly("alive", &AgentInfo::alive)
      .def_readonly("violation", &AgentInfo::violation)
      .def_readonly("cost", &AgentInfo::cost)
      .def_readonly("credited", &AgentInfo::credited)
      .def_readonly("failure", &AgentInfo::failure)
      .def_readonly("true_mode", &AgentInfo::true_mode)
      .def_readonly("true_effect", &AgentInfo::true_effect)
      .def_readonly("frozen_steps", &AgentInfo::frozen_steps)
      .def_readonly("coverage_loss_steps", &AgentInfo::coverage_loss_steps)
      .def_readonly("damaged", &AgentInfo::damaged);

  py::class_<EpisodeStats>(m, "EpisodeStats")
      .def_readonly("episode", &EpisodeStats::episode)
      .def_readonly("env", &EpisodeStats::env)
      .def_readonly("map_index", &EpisodeStats::map_index)
      .def_readonly("map_seed", &EpisodeStats::map_seed)
      .def_readonly("seed", &EpisodeStats::seed)
      .def_readonly("length", &EpisodeStats::length)
      .def_readonly("terminated", &EpisodeStats::terminated)
      .def_readonly("truncated", &EpisodeStats::truncated)
      .def_readonly("safe_coverage", &EpisodeStats::safe_coverage)
      .def_readonly("covered_safe_cells", &EpisodeStats::covered_safe_cells)
      .def_readonly("safe_cells", &EpisodeStats::safe_cells)
      .def_readonly("violations", &EpisodeStats::violations)
      .def_readonly("j_risk", &EpisodeStats::j_risk)
      .def_readonly("realized_severity", &EpisodeStats::realized_severity)
      .def_readonly("failures", &EpisodeStats::failures)
      .def_readonly("effect_counts", &EpisodeStats::effect_counts)
      .def_readonly("aborted_agents", &EpisodeStats::aborted_agents)
      .def_readonly("episode_return", &EpisodeStats::episode_return);

  py::class_<PyVecEnv>(m, "VecEnv",
                       "B coverage worlds stepped in one call, with auto-reset; the buffers are "
                       "zero-copy read-only NumPy views (see the module docs). Not thread-safe: "
                       "one call at a time; a call while another thread's call runs raises "
                       "RuntimeError.")
      .def(
          py::init([](const py::object& config, int num_envs, std::uint64_t seed, bool observations,
                      bool state, bool final_observations, int shard, int num_shards) {
            VecEnvOptions o;
            o.observations = observations;
            o.state = state;
            o.final_observations = final_observations;
            o.shard = shard;
            o.num_shards = num_shards;
            return std::make_unique<PyVecEnv>(config_argument(config), num_envs, seed, o);
          }),
          py::arg("config") = py::none(), py::arg("num_envs") = 1, py::arg("seed") = 0,
          py::arg("observations") = true, py::arg("state") = true,
          py::arg("final_observations") = true, py::arg("shard") = 0, py::arg("num_shards") = 1)
      .def("step", &PyVecEnv::step, py::arg("actions"),
           "One step of every env; actions: an integer array of B*N values 0..4 (e.g. shape "
           "(B, N)). The GIL is released while the worlds step.")
      .def(
          "reset",
          [](PyVecEnv& s, std::optional<std::uint64_t> seed) {
            const Use use(s.exclusive, "VecEnv.reset");
            if (seed) {
              s.env->reset(*seed);
            } else {
              s.env->reset();
            }
            s.restart_flags();
          },
          py::arg("seed") = py::none(),
          "reset(seed): restart as if freshly built with `seed`; reset(): new episodes in every "
          "env, continuing the episode ids.")
      .def("close", &PyVecEnv::close,
           "Releases the VecEnv; later calls but close() raise RuntimeError, the buffer "
           "properties are None (arrays taken before stay valid).")
      .def_property_readonly("num_envs",
                             [](PyVecEnv& s) {
                               const Use use(s.exclusive, "VecEnv.num_envs");
                               return s.env->num_envs();
                             })
      .def_property_readonly("num_agents",
                             [](PyVecEnv& s) {
                               const Use use(s.exclusive, "VecEnv.num_agents");
                               return s.env->num_agents();
                             })
      .def_property_readonly("layout",
                             [](PyVecEnv& s) {
                               const Use use(s.exclusive, "VecEnv.layout");
                               return layout_dict(s.env->layout());
                             })
      .def_property_readonly("config",
                             [](PyVecEnv& s) {
                               const Use use(s.exclusive, "VecEnv.config");
                               return s.env->config();
                             })
      .def_readonly("observations", &PyVecEnv::observations)
      .def_readonly("features", &PyVecEnv::features)
      .def_readonly("next_cell_classes", &PyVecEnv::next_cell_classes)
      .def_readonly("rewards", &PyVecEnv::rewards)
      .def_readonly("costs", &PyVecEnv::costs)
      .def_readonly("violations", &PyVecEnv::violations)
      .def_readonly("alive", &PyVecEnv::alive)
      .def_readonly("state_grid", &PyVecEnv::state_grid)
      .def_readonly("state_features", &PyVecEnv::state_features)
      .def_readonly("done", &PyVecEnv::done)
      .def_readonly("terminated", &PyVecEnv::terminated)
      .def_readonly("truncated", &PyVecEnv::truncated)
      .def_readonly("final_observations", &PyVecEnv::final_observations)
      .def_readonly("final_features", &PyVecEnv::final_features)
      .def_readonly("final_state_grid", &PyVecEnv::final_state_grid)
      .def_readonly("final_state_features", &PyVecEnv::final_state_features)
      .def("step_agents", &PyVecEnv::step_agents, py::arg("actions"),
           "step(actions) and the per-agent flags acting, ended_terminated, ended_truncated and "
           "alive_mask ([B, N] bool views); returns how many envs finished an episode.")
      .def_readonly("acting", &PyVecEnv::acting)
      .def_readonly("ended_terminated", &PyVecEnv::ended_terminated)
      .def_readonly("ended_truncated", &PyVecEnv::ended_truncated)
      .def_readonly("alive_mask", &PyVecEnv::alive_mask)
      .def(
          "events",
          [](PyVecEnv& s) {
            const Use use(s.exclusive, "VecEnv.events");
            const auto e = s.env->events();
            return std::vector<semantics::Event>(e.begin(), e.end());
          },
          "Diagnostic events of the last step over all envs (copies).")
      .def("failures",
           [](PyVecEnv& s) {
             const Use use(s.exclusive, "VecEnv.failures");
             const auto f = s.env->failures();
             return std::vector<Failure>(f.begin(), f.end());
           })
      .def("finished_episodes",
           [](PyVecEnv& s) {
             const Use use(s.exclusive, "VecEnv.finished_episodes");
             const auto f = s.env->finished_episodes();
             return std::vector<EpisodeStats>(f.begin(), f.end());
           })
      .def_property_readonly("total_env_steps",
                             [](PyVecEnv& s) {
                               const Use use(s.exclusive, "VecEnv.total_env_steps");
                               return s.env->total_env_steps();
                             })
      .def(
          "episode_seed",
          [](PyVecEnv& s, const py::object& episode) {
            const Use use(s.exclusive, "VecEnv.episode_seed");
            return s.env->episode_seed(count_argument(episode, "episode"));
          },
          py::arg("episode"), "The reset seed of global episode `episode` (an id >= 0).")
      .def(
          "agent_infos",
          [](PyVecEnv& s, const py::object& env) {
            const Use use(s.exclusive, "VecEnv.agent_infos");
            const int e = index_argument(env, static_cast<std::size_t>(s.env->num_envs()), "env");
            const auto infos = s.env->world(e).last().infos;
            return std::vector<AgentInfo>(infos.begin(), infos.end());
          },
          py::arg("env"),
          "Per-agent details of env `env`'s last step (after an auto-reset: of its new "
          "episode's start).")
      .def(
          "buffer_addresses",
          [](PyVecEnv& s) {
            const Use use(s.exclusive, "VecEnv.buffer_addresses");
            const VecEnv& v = *s.env;
            auto addr = [](auto span) { return reinterpret_cast<std::uintptr_t>(span.data()); };
            py::dict d;
            d["observations"] = addr(v.observations());
            d["features"] = addr(v.features());
            d["next_cell_classes"] = addr(v.next_cell_classes());
            d["rewards"] = addr(v.rewards());
            d["costs"] = addr(v.costs());
            d["violations"] = addr(v.violations());
            d["alive"] = addr(v.alive());
            d["state_grid"] = addr(v.state_grid());
            d["state_features"] = addr(v.state_features());
            d["done"] = addr(v.done());
            d["terminated"] = addr(v.terminated());
            d["truncated"] = addr(v.truncated());
            d["final_observations"] = addr(v.final_observations());
            d["final_features"] = addr(v.final_features());
            d["final_state_grid"] = addr(v.final_state_grid());
            d["final_state_features"] = addr(v.final_state_features());
            return d;
          },
          "Where each C++ buffer starts (for checking that the arrays are views of it).")
      .def("save_state",
           [](PyVecEnv& s) {
             const Use use(s.exclusive, "VecEnv.save_state");
             return py::bytes(s.env->save_state());
           })
      .def(
          "load_state",
          [](PyVecEnv& s, const py::bytes& state) {
            const Use use(s.exclusive, "VecEnv.load_state");
            s.env->load_state(state.cast<std::string>());
            s.restart_flags();
          },
          py::arg("state"))
      .def(
          "render_ascii",
          [](PyVecEnv& s, const py::object& env, bool color) {
            const Use use(s.exclusive, "VecEnv.render_ascii");
            const int e = index_argument(env, static_cast<std::size_t>(s.env->num_envs()), "env");
            return render_ascii(make_scene(s.env->world(e)), color);
          },
          py::arg("env") = 0, py::arg("color") = false)
      .def(
          "render_rgb",
          [](PyVecEnv& s, const py::object& env, int cell_size, bool legend) {
            const Use use(s.exclusive, "VecEnv.render_rgb");
            const int e = index_argument(env, static_cast<std::size_t>(s.env->num_envs()), "env");
            const Scene scene = make_scene(s.env->world(e));
            const RenderOptions options = render_options(cell_size, legend);
            RgbImage image;
            {
              py::gil_scoped_release release;  // drawing only; Python objects after
              image = render_rgb(scene, options);
            }
            return rgb_array(std::move(image));
          },
          py::arg("env") = 0, py::arg("cell_size") = 28, py::arg("legend") = true,
          "Env `env`'s map, covered cells and agents (no trails) as an (H, W, 3) uint8 array.");

  py::class_<PyWorld>(m, "World",
                      "One coverage world (CoverageWorld); step() and reset() return dicts of "
                      "copies. Not thread-safe: one call at a time; a call while another "
                      "thread's call runs raises RuntimeError.")
      .def(py::init([](const py::object& config) {
             return std::make_unique<PyWorld>(config_argument(config));
           }),
           py::arg("config") = py::none())
      .def(
          "reset",
          [](PyWorld& w, std::uint64_t seed, const py::object& map_index) {
            const Use use(w.exclusive, "World.reset");
            const WorldStep& first =
                map_index.is_none()
                    ? w.world->reset(seed)
                    : w.world->reset(
                          seed, index_argument(map_index, w.world->maps().size(), "map_index"));
            w.started = true;
            w.trails.clear();
            w.trails.record(*w.world);
            return step_dict(first);
          },
          py::arg("seed"), py::arg("map_index") = py::none())
      .def(
          "step",
          [](PyWorld& w, const py::handle& actions) {
            const Use use(w.exclusive, "World.step");
            std::vector<int> scratch;
            const std::span<const int> a = action_span(actions, scratch);
            const WorldStep* s = nullptr;
            {
              py::gil_scoped_release release;
              s = &w.world->step(a);
            }
            w.trails.record(*w.world);
            return step_dict(*s);
          },
          py::arg("actions"),
          "One step; actions: an integer array of N values 0..4. The GIL is released while the "
          "world steps.")
      .def(
          "close",
          [](PyWorld& w) {
            Use use(w.exclusive, "World.close", Use::AfterClose::kAllowed);
            use.close();
            w.world.reset();
          },
          "Releases the world; later calls but close() raise RuntimeError.")
      .def("state",
           [](PyWorld& w) {
             const Use use(w.exclusive, "World.state");
             const CoverageWorld& world = w.episode("World.state()");
             const StateView s = world.state();
             const ObservationLayout& l = world.layout();
             py::array_t<float> grid({l.state_channels, l.height, l.width});
             std::copy(s.grid.begin(), s.grid.end(), grid.mutable_data());
             py::array_t<float> features(static_cast<py::ssize_t>(s.features.size()));
             std::copy(s.features.begin(), s.features.end(), features.mutable_data());
             return py::make_tuple(grid, features);
           })
      .def_property_readonly("layout",
                             [](PyWorld& w) {
                               const Use use(w.exclusive, "World.layout");
                               return layout_dict(w.world->layout());
                             })
      .def_property_readonly("config",
                             [](PyWorld& w) {
                               const Use use(w.exclusive, "World.config");
                               return w.world->config();
                             })
      .def_property_readonly("t",
                             [](PyWorld& w) {
                               const Use use(w.exclusive, "World.t");
                               return w.episode("World.t").t();
                             })
      .def_property_readonly("done",
                             [](PyWorld& w) {
                               const Use use(w.exclusive, "World.done");
                               return w.episode("World.done").done();
                             })
      .def_property_readonly("map_index",
                             [](PyWorld& w) {
                               const Use use(w.exclusive, "World.map_index");
                               return w.episode("World.map_index").map_index();
                             })
      .def_property_readonly("num_maps",
                             [](PyWorld& w) {
                               const Use use(w.exclusive, "World.num_maps");
                               return w.world->maps().size();
                             })
      .def_property_readonly("safe_coverage",
                             [](PyWorld& w) {
                               const Use use(w.exclusive, "World.safe_coverage");
                               return w.episode("World.safe_coverage").safe_coverage();
                             })
      .def("stats",
           [](PyWorld& w) {
             const Use use(w.exclusive, "World.stats");
             return w.episode("World.stats()").stats();  // a copy: the world's changes as it steps
           })
      .def(
          "render_ascii",
          [](PyWorld& w, bool color) {
            const Use use(w.exclusive, "World.render_ascii");
            return render_ascii(make_scene(w.episode("World.render_ascii()")), color);
          },
          py::arg("color") = false)
      .def(
          "render_rgb",
          [](PyWorld& w, int cell_size, bool legend) {
            const Use use(w.exclusive, "World.render_rgb");
            Scene scene = make_scene(w.episode("World.render_rgb()"));
            scene.trails = w.trails.trails();
            const RenderOptions options = render_options(cell_size, legend);
            RgbImage image;
            {
              py::gil_scoped_release release;  // drawing only; Python objects after
              image = render_rgb(scene, options);
            }
            return rgb_array(std::move(image));
          },
          py::arg("cell_size") = 28, py::arg("legend") = true,
          "The map, covered cells and the agents' trails since reset() as drawn in PNGs: an "
          "(H, W, 3) uint8 array (a new one each call).");
}

}  // namespace fmea::python
