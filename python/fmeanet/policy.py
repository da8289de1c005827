"""Trained policies from Python: `fmeanet.policy.load(checkpoint_dir)`.

The network runs in fmeanet's C++ library (LibTorch, linked into the extension), so this needs no
PyTorch; `import fmeanet` alone never loads LibTorch, this module does.

    policy = fmeanet.policy.load("runs/demo/checkpoint")
    actions = policy.act(observations)            # what the policy does, sampled
    out = policy.forward(view, features)          # logits, cause beliefs, risk

- `act(observations, features=None, deterministic=False)` takes the observations as every
  fmeanet env gives them: `vector_env`'s {"view": (B, N, C, V, V), "features": (B, N, F)} or
  arrays with any leading shape, returning integer actions of that leading shape;
  `parallel_env`'s {agent: {"view", "features"}} returning {agent: action}. Actions are sampled
  from the policy's distribution with this Policy's generator (`seed` at load, or `reseed(s)`),
  or its argmax with `deterministic=True`.
- GRU actors keep each agent's state between calls: per row for arrays (reset when the number
  of rows changes, or where `starts` is True: the first step of an episode), per agent name for
  parallel_env dicts (an agent's state starts at zero when it first appears after `reset()`).
  Call `reset()` at every new episode. Feedforward actors have no state.
- `forward(view, features, hidden=None)`: stateless, rows (B, C, V, V) and (B, F); returns a dict
  of `logits` (B, 5), `cause_probs` (B, T, |C| + 1), `risk` (B, T) and, for a GRU actor,
  `hidden` (B, H), as the TorchScript export does.
- `export_torchscript(path)` writes the actor for `torch.jit.load` (as `fmeanet
  export-torchscript`); `config` is the training config (a dict), `env_config` the world it was
  trained in (an `fmeanet.EnvConfig`: `vector_env(config=policy.env_config)`), `shape` the
  network's sizes.

Not thread-safe: one call at a time (a second thread's call raises RuntimeError).
"""
import json
import os
from collections.abc import Mapping

import numpy as np

from . import _fmeanet  # noqa: F401  (its exception translators serve _policy too)
from ._fmeanet import EnvConfig
from ._policy import Policy as _Policy


class Policy:
    def __init__(self, compiled, seed=0):
        self._p = compiled
        self.shape = compiled.shape
        self.config = json.loads(compiled.config_json)
        self.env_config = EnvConfig.parse(compiled.env_config_json, "<checkpoint config>")
        self.agent_steps = compiled.agent_steps
        self._rng = np.random.default_rng(seed)
        self._gru = self.shape["actor_gru"]
        self.reset()

    def reseed(self, seed):
        """Restarts the generator actions are sampled from."""
        self._rng = np.random.default_rng(seed)

    def reset(self):
        """Forgets the GRU actor's state (call at every new episode); no-op for feedforward."""
        self._row_state = None
        self._agent_state = {}

    def forward(self, view, features, hidden=None):
        return self._p.forward(view, features, hidden)

    def export_torchscript(self, path):
        self._p.export_torchscript(str(path))

    def act(self, observations, features=None, deterministic=False, starts=None):
        if isinstance(observations, Mapping) and "view" not in observations:
            if features is not None or starts is not None:
                raise ValueError("act({agent: observation}): features and starts come from the "
                                 "observations and episode, not arguments")
            return self._act_agents(observations, deterministic)
        if isinstance(observations, Mapping):
            if features is not None:
                raise ValueError("act(observations): give features inside the dict or as an "
                                 "argument, not both")
            view, features = observations["view"], observations["features"]
        else:
            view = observations
            if features is None:
                raise ValueError("act(view, features): features missing")
        view, features = np.asarray(view), np.asarray(features)
        lead = view.shape[:-3]
        if features.shape[:-1] != lead:
            raise ValueError(f"view {view.shape} and features {features.shape}: expected the "
                             "same leading shape (one row of each per agent)")
        rows = int(np.prod(lead, dtype=np.int64))
        view = view.reshape((rows,) + view.shape[-3:])
        features = features.reshape((rows,) + features.shape[-1:])
        hidden = None
        if self._gru:
            if self._row_state is None or len(self._row_state) != rows:
                self._row_state = np.zeros((rows, self.shape["hidden"]), np.float32)
            if starts is not None:
                self._row_state[np.asarray(starts, dtype=bool).reshape(rows)] = 0.0
            hidden = self._row_state
        out = self._p.forward(view, features, hidden)
        if self._gru:
            self._row_state = out["hidden"]
        return self._choose(out["logits"], deterministic).reshape(lead)

    def _act_agents(self, observations, deterministic):
        agents = list(observations)
        if not agents:
            return {}
        view = np.stack([observations[a]["view"] for a in agents])
        features = np.stack([observations[a]["features"] for a in agents])
        hidden = None
        if self._gru:
            zero = np.zeros(self.shape["hidden"], np.float32)
            hidden = np.stack([self._agent_state.get(a, zero) for a in agents])
        out = self._p.forward(view, features, hidden)
        if self._gru:
            self._agent_state = dict(zip(agents, out["hidden"]))
        return dict(zip(agents, (int(a) for a in self._choose(out["logits"], deterministic))))

    def _choose(self, logits, deterministic):
        if deterministic:
            return np.argmax(logits, axis=1)
        z = logits - logits.max(axis=1, keepdims=True)
        p = np.exp(z)
        cdf = np.cumsum(p, axis=1)
        u = self._rng.random(len(logits)) * cdf[:, -1]
        return np.minimum((cdf < u[:, None]).sum(axis=1), logits.shape[1] - 1)


def load(path, seed=0):
    """The policy of a checkpoint folder (`fmeanet train`'s OUT/checkpoint), read-only."""
    return Policy(_Policy.load(os.fspath(path)), seed)
