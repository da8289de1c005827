"""Vectorized multi-agent access: `vector_env(num_envs, **config)` over the C++ `VecEnv`.

Gymnasium's vector API (1.x) in the multi-agent shape: every array is batched
(num_envs, num_agents, ...), NumPy, and a zero-copy view of a C++ buffer unless `copy=True`.

- `reset(seed=None, options=None) -> (observations, infos)`. `seed` (an integer 0..2**64-1)
  restarts the worlds as `VecEnv.reset(seed)` does: world b plays episodes b, b + B, ... in the
  order they start, episode e on map e mod num_maps with every draw seeded from (seed, e), so every
  world plays its own episodes and the same seed the same ones (`episode_seed(e)`). Without a seed
  the first reset is that of seed 0 and later ones start new episodes in every world. Options
  this env does not know (it takes none) are ignored with a UserWarning, once per key.
- `step(actions) -> (observations, rewards, terminations, truncations, infos)`: `actions` an
  integer array (num_envs, num_agents) of values 0..4 (`action_space`); an agent out of its
  episode may be given any of them (it is ignored). With `costs="tuple"`, safety-gymnasium's
  (observations, rewards, costs, terminations, truncations, infos).
- observations: {"view": float32 (B, N, C, V, V), "features": float32 (B, N, F)}; rewards the
  team reward of each world repeated per agent, float32 (B, N); terminations / truncations bool
  (B, N): an agent that was acting ended its episode in this step (an abort is a termination,
  even in the step that truncates its world's episode; the episode's end ends every acting agent's).
- Padding, never removal: aborted agents keep their rows. `infos["alive"]` (B, N) bool says which
  agents act in the next step; `infos["acting"]` which ones acted in this one (their rewards,
  costs and terminations are the ones to learn from; the others' are padding).
- Auto-reset: `metadata["autoreset_mode"]` is same-step (Gymnasium's `AutoresetMode.SAME_STEP`
  when gymnasium is importable, else its value "SameStep"): a world whose episode ends in a step
  returns that step's rewards and flags but already the first observation of its next episode;
  `infos["final_obs"]` (an object array of B, None but where `infos["_final_obs"]` is True) holds
  the last observation of the episode that ended, `infos["final_info"]["episode"]` its
  fmeanet.EpisodeStats (safe coverage, J_risk, ...), as Gymnasium's vector envs give them.
- `infos["cost"]` (B, N) float32: each agent's cost this step, w_k of the cell it stands in
  (safety-gymnasium's Gymnasium-wrapper convention); `infos["violation"]` (B, N) float32 1 in a
  hazard. Every batched info has Gymnasium's "_key" mask, all True here.
- `render()`: render_mode "rgb_array" a tuple of (H, W, 3) uint8 pictures, "ansi" a tuple of ASCII
  maps, one per world. `state()`: the centralized state of each world, float32 (B, S) (a copy).
- The arrays are views: the next step or reset rewrites them. Keep one past that with `.copy()`,
  or build the env with `copy=True` (then every step returns new arrays, as Gymnasium's
  SyncVectorEnv does by default).
- `close()` releases the VecEnv; later calls raise RuntimeError.

Not thread-safe, like the VecEnv under it: one call at a time.
"""
import numpy as np

from . import spaces
from ._checks import check_costs, check_render_mode, known_reset_options, seed_value
from ._fmeanet import EnvConfig, VecEnv

try:  # pragma: no cover - depends on the machine
    from gymnasium.vector import AutoresetMode as _AutoresetMode
    AUTORESET_MODE = _AutoresetMode.SAME_STEP
except ImportError:  # Debian 12 has no gymnasium package
    AUTORESET_MODE = "SameStep"

RENDER_MODES = ("rgb_array", "ansi")
_BATCHED_INFOS = ("cost", "violation", "alive", "acting")  # views; the "_key" masks are constant


class VectorEnv:
    metadata = {"name": "fmeanet_coverage_v0", "autoreset_mode": AUTORESET_MODE,
                "render_modes": list(RENDER_MODES), "render_fps": 4}

    def __init__(self, num_envs=1, config=None, render_mode=None, costs="infos", copy=False,
                 state=True, **fields):
        if config is not None and fields:
            raise ValueError("give either config or config fields, not both")
        check_render_mode(render_mode, RENDER_MODES)
        check_costs(costs)
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs = {num_envs!r} ({type(num_envs).__name__}), expected an "
                             "integer >= 1")
        self.render_mode = render_mode
        self.costs = costs
        self._six = costs == "tuple"
        self.copy = bool(copy)
        self._vec = VecEnv(EnvConfig(**fields) if fields else config, int(num_envs), 0,
                           state=state)
        self._started = False
        self._warned_options = set()
        layout = self._vec.layout
        b, n = self._vec.num_envs, self._vec.num_agents
        self.num_envs = b
        self.num_agents = n
        self.possible_agents = [f"agent_{i}" for i in range(n)]
        view_shape = (layout["channels"], layout["view"], layout["view"])
        teammates = float(max(1, n - 1))  # the teammate channel counts the others on a cell
        self.single_observation_space = spaces.Dict({
            "view": spaces.Box(0.0, teammates, view_shape, np.float32),
            "features": spaces.Box(-1.0, 1.0, (layout["features"],), np.float32),
        })
        self.observation_space = spaces.Dict({
            "view": spaces.Box(0.0, teammates, (b, n) + view_shape, np.float32),
            "features": spaces.Box(-1.0, 1.0, (b, n, layout["features"]), np.float32),
        })
        self.single_action_space = spaces.Discrete(5)
        self.action_space = spaces.MultiDiscrete(np.full((b, n), 5))
        v = self._vec
        self._observations = {"view": v.observations, "features": v.features}
        mask = np.ones(b, dtype=bool)
        mask.flags.writeable = False
        self._info_views = {"cost": v.costs, "_cost": mask, "violation": v.violations,
                            "_violation": mask, "alive": v.alive_mask, "_alive": mask,
                            "acting": v.acting, "_acting": mask}
        self._step_views = (self._observations, v.rewards, v.ended_terminated, v.ended_truncated)

    # ---- Gymnasium's vector API ----
    @property
    def unwrapped(self):
        return self

    @property
    def vec_env(self):
        """The fmeanet.VecEnv under this env (its buffers, events, failures, save_state, ...)."""
        self._require_open("vec_env")
        return self._vec

    def reset(self, seed=None, options=None):
        self._require_open("reset")
        known_reset_options(options, self._warned_options, known=())
        if seed is not None:
            self._vec.reset(seed_value(seed))
        elif self._started:
            self._vec.reset()
        else:
            self._vec.reset(0)
        self._started = True
        return self._out(self._observations), self._infos()

    def step(self, actions):
        if self._vec is None or not self._started:
            self._require_open("step")
            raise RuntimeError("step() before reset(): call reset(seed)")
        finished = self._vec.step_agents(actions)
        # The views are the same objects every step: only the dicts around them are new.
        observations, rewards, terminations, truncations = self._step_views
        if self.copy:
            observations = {k: a.copy() for k, a in observations.items()}
            rewards, terminations, truncations = rewards.copy(), terminations.copy(), \
                truncations.copy()
            infos = self._infos()
        else:
            observations, infos = dict(observations), dict(self._info_views)
        if finished:
            self._add_final(infos)
        if self._six:
            return observations, rewards, infos["cost"], terminations, truncations, infos
        return observations, rewards, terminations, truncations, infos

    def render(self):
        self._require_open("render")
        if self.render_mode == "rgb_array":
            return tuple(self._vec.render_rgb(e) for e in range(self.num_envs))
        if self.render_mode == "ansi":
            return tuple(self._vec.render_ascii(e) for e in range(self.num_envs))
        return None

    def state(self):
        """The centralized state of each world: its grid flattened, then its features (copies)."""
        self._require_open("state")
        v = self._vec
        if v.state_grid is None:
            raise RuntimeError("state(): this env was made with state=False")
        return np.concatenate([v.state_grid.reshape(self.num_envs, -1), v.state_features], axis=1)

    def episode_seed(self, episode):
        """The seed of global episode `episode`. Ids follow the order in which episodes start:
        0..B-1 (world b plays b) at reset(seed), then one per episode end, in world order within
        a step; episode e plays map e mod num_maps."""
        self._require_open("episode_seed")
        return self._vec.episode_seed(episode)

    def close(self):
        """Releases the VecEnv; reset, step, state and render raise RuntimeError afterwards."""
        if self._vec is not None:
            self._vec.close()
            self._vec = None

    # ---- helpers ----
    def _require_open(self, method):
        if self._vec is None:
            raise RuntimeError(f"{method}() after close(): this env is closed")

    def _out(self, observations):
        """A new dict of the observation views, or of copies of them with copy=True."""
        if self.copy:
            return {k: a.copy() for k, a in observations.items()}
        return dict(observations)

    def _infos(self):
        infos = dict(self._info_views)
        if self.copy:
            for key in _BATCHED_INFOS:
                infos[key] = infos[key].copy()
        return infos

    def _add_final(self, infos):
        """Gymnasium's same-step final_obs / final_info for the worlds whose episode ended."""
        v = self._vec
        done = v.done > 0
        final_obs = np.full(self.num_envs, None, dtype=object)
        episodes = np.full(self.num_envs, None, dtype=object)
        for e, stats in zip(np.flatnonzero(done), v.finished_episodes()):
            final_obs[e] = {"view": v.final_observations[e].copy(),
                            "features": v.final_features[e].copy()}
            episodes[e] = stats
        infos["final_obs"], infos["_final_obs"] = final_obs, done
        infos["final_info"] = {"episode": episodes, "_episode": done}
        infos["_final_info"] = done


def vector_env(num_envs=1, render_mode=None, costs="infos", copy=False, **config):
    """A VectorEnv of `num_envs` worlds with these EnvConfig fields (docs/formats.md)."""
    return VectorEnv(num_envs, render_mode=render_mode, costs=costs, copy=copy, **config)
