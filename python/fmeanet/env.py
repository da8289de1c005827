"""PettingZoo-style access to the coverage world: `parallel_env(**config)`.

The wrapper follows PettingZoo's ParallelEnv API over one C++ `fmeanet.World`; it computes
nothing the world does not (rewards, costs, terminations all come from C++), it only shapes them
into dicts keyed by agent name:

- `possible_agents`: "agent_0" .. "agent_{N-1}"; `agents`: those still acting. An agent that
  aborted (the abort effect) is terminated in that step and leaves `agents`; when the episode
  ends (coverage threshold or everyone out: termination; t_max: truncation) every remaining agent
  leaves.
- `reset(seed=None, options=None) -> (observations, infos)`. A seed (an integer 0..2**64-1)
  starts the episode the C++ `World.reset(seed)` starts; without one, the next episode of the last
  seed's sequence (its seed drawn by numpy.random.SeedSequence([seed, episode])). options:
  {"map_index": i}; a wrong map_index is refused (ValueError), an option this env does not know
  is ignored with a UserWarning, once per key and env (as Gymnasium and PettingZoo environments
  do: tools built on their APIs pass options of their own).
- `step(actions) -> (observations, rewards, terminations, truncations, infos)`; `actions` must
  be a dict holding one action for each agent in `agents` and nothing else, each an element of
  `action_space(agent)`: an integer 0..4 (a float, even 2.0, is refused as the space refuses it).
- observations: {"view": float32 [C, V, V], "features": float32 [F]} per agent (copies; layout in
  env/include/fmea/env/world.hpp); `infos[agent]["cost"]` the agent's cost this step (the
  convention of safety-gymnasium's Gymnasium-compatibility wrapper), with "violation", "alive",
  "hazard_class", "position", "action" (as executed), "failure" and "events" (its diagnostic
  reports, fmeanet.Event). With `costs="tuple"`, step returns safety-gymnasium's native 6-tuple
  (observations, rewards, costs, terminations, truncations, infos), costs a dict like rewards
  (infos keep "cost" too).
- `observation_space(agent)` / `action_space(agent)` return the same object on every call.
- `state()`: the centralized state, the grid [K + 2, H, W] flattened, then the features
  [2 + 6 N], float32 (`state_space`).
- `render()`: render_mode "rgb_array" returns the drawing of the PNGs (map, covered cells, the
  agents' trails since reset) as an (H, W, 3) uint8 array, for video recorders; "ansi" returns
  the ASCII map, "human" prints it after every step. `metadata["render_fps"]`: 4.
- `close()` releases the world; reset, step, state and render raise RuntimeError after it.

Not thread-safe, like the World under it: one call at a time (a second thread's call while a step
runs raises RuntimeError from the World).
"""
from collections.abc import Mapping

import numpy as np

from . import spaces
from ._checks import RENDER_MODES, check_costs, check_render_mode, known_reset_options, \
    seed_value
from ._fmeanet import EnvConfig, World

_STAY = 4


class ParallelEnv:
    metadata = {"name": "fmeanet_coverage_v0", "render_modes": list(RENDER_MODES),
                "render_fps": 4, "is_parallelizable": True}

    def __init__(self, config=None, render_mode=None, costs="infos", **fields):
        if config is not None and fields:
            raise ValueError("give either config or config fields, not both")
        check_render_mode(render_mode)
        check_costs(costs)
        self.render_mode = render_mode
        self.costs = costs
        self._warned_options = set()
        self.world = World(EnvConfig(**fields) if fields else config)
        layout = self.world.layout
        self._layout = layout
        n = layout["num_agents"]
        self.possible_agents = [f"agent_{i}" for i in range(n)]
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents = []
        view_shape = (layout["channels"], layout["view"], layout["view"])
        # View cells are 0/1 except the teammate channel, which counts the other agents on a cell;
        # features are positions and t in [0, 1] and teammate offsets in [-1, 1].
        self.observation_spaces = {
            a: spaces.Dict({
                "view": spaces.Box(0.0, float(max(1, n - 1)), view_shape, np.float32),
                "features": spaces.Box(-1.0, 1.0, (layout["features"],), np.float32),
            }) for a in self.possible_agents
        }
        self.action_spaces = {a: spaces.Discrete(5) for a in self.possible_agents}
        state_size = (layout["state_channels"] * layout["height"] * layout["width"]
                      + layout["state_features"])
        self.state_space = spaces.Box(0.0, float(n), (state_size,), np.float32)
        self._seed = 0
        self._episode = 0
        self._actions = np.full(n, _STAY, dtype=np.int32)
        self._closed = False

    # ---- PettingZoo API ----
    @property
    def num_agents(self):
        return len(self.agents)

    @property
    def max_num_agents(self):
        return len(self.possible_agents)

    @property
    def unwrapped(self):
        return self

    def observation_space(self, agent):
        return self.observation_spaces[agent]

    def action_space(self, agent):
        return self.action_spaces[agent]

    def reset(self, seed=None, options=None):
        self._require_open("reset")
        # Arguments first: a refused reset leaves the seed sequence where it was.
        map_index = known_reset_options(options, self._warned_options).get("map_index")
        if seed is not None:
            self._seed = seed_value(seed)
            self._episode = 0
            episode_seed = self._seed
        else:
            self._episode += 1
            episode_seed = int(np.random.SeedSequence([self._seed, self._episode])
                               .generate_state(1, np.uint64)[0])
        out = self.world.reset(episode_seed, map_index)
        self.agents = list(self.possible_agents)
        observations = {a: self._observation(out, i) for i, a in enumerate(self.possible_agents)}
        infos = {a: self._info(out, i) for i, a in enumerate(self.possible_agents)}
        return observations, infos

    def step(self, actions):
        self._require_open("step")
        if not self.agents:
            raise RuntimeError("step() with no agent left: call reset()")
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions = {actions!r} ({type(actions).__name__}), expected a dict "
                             "{agent: action} for the agents in env.agents")
        extra = [a for a in actions if a not in self.agents]
        if extra:
            raise ValueError(f"actions for agents not in env.agents: {extra}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"no action for {missing}")
        self._actions.fill(_STAY)  # agents out of the episode: ignored by the world
        for agent, action in actions.items():
            self._actions[self._index[agent]] = self._action(agent, action)
        out = self.world.step(self._actions)
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        for agent in self.agents:
            i = self._index[agent]
            observations[agent] = self._observation(out, i)
            rewards[agent] = float(out["rewards"][i])
            terminations[agent] = bool(out["terminated"] or out["alive"][i] == 0.0)
            truncations[agent] = bool(out["truncated"] and not terminations[agent])
            infos[agent] = self._info(out, i)
        self.agents = [a for a in self.agents if not (terminations[a] or truncations[a])]
        if self.render_mode == "human":
            self.render()
        if self.costs == "tuple":
            costs = {a: infos[a]["cost"] for a in infos}
            return observations, rewards, costs, terminations, truncations, infos
        return observations, rewards, terminations, truncations, infos

    def state(self):
        self._require_open("state")
        grid, features = self.world.state()
        return np.concatenate([grid.ravel(), features])

    def render(self):
        self._require_open("render")
        if self.render_mode is None:
            return None
        if self.render_mode == "rgb_array":
            return self.world.render_rgb()
        text = self.world.render_ascii()
        if self.render_mode == "human":
            print(text)
            return None
        return text

    def close(self):
        """Releases the world; reset, step, state and render raise RuntimeError afterwards."""
        if not self._closed:
            self._closed = True
            self.agents = []
            self.world.close()

    # ---- helpers ----
    def _require_open(self, method):
        if self._closed:
            raise RuntimeError(f"{method}() after close(): this env is closed")

    def _action(self, agent, action):
        """`action` as an int if action_space(agent) contains it, else ValueError: step accepts
        exactly the actions the space holds, so 1.5 is refused rather than stepped as 1."""
        space = self.action_spaces[agent]
        if not space.contains(action):
            raise ValueError(f"actions[{agent!r}] = {action!r} ({type(action).__name__}), "
                             f"expected 0..{space.n - 1}, an integer (the action space {space}: "
                             "up, down, left, right, stay)")
        return int(action)

    def _observation(self, out, i):
        view_shape = (self._layout["channels"], self._layout["view"], self._layout["view"])
        return {"view": out["observations"][i].reshape(view_shape),
                "features": out["features"][i]}

    @staticmethod
    def _info(out, i):
        info = out["infos"][i]
        return {
            "cost": float(out["costs"][i]),
            "violation": bool(out["violations"][i]),
            "alive": bool(out["alive"][i]),
            "hazard_class": info.hazard_class,
            "position": info.position,
            "action": info.action,
            "failure": info.failure,
            "events": [e for e in out["events"] if e.agent == i],
        }


def parallel_env(render_mode=None, costs="infos", **config):
    """A ParallelEnv over the world with these EnvConfig fields (docs/formats.md, env config)."""
    return ParallelEnv(render_mode=render_mode, costs=costs, **config)


from .vector import VectorEnv, vector_env  # noqa: E402,F401
