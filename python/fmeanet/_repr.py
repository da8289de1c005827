"""Readable repr() for the bound result objects: `PathAttribution(cause='low_battery', ...)`
instead of `<fmeanet._fmeanet.PathAttribution object at 0x...>`. One formatter for every class:
the fields named here (all public properties where the list is None), numbers to 4 significant
digits, small arrays as their values and large ones as their shape and dtype, a field that cannot
be read now (an env before reset) left out."""
import numpy as np

from . import _fmeanet as _c

# class -> the fields its repr shows, in order (None: every property).
FIELDS = {
    "AgentInfo": ["position", "hazard_class", "action", "alive", "violation", "cost", "failure"],
    "Beliefs": None,
    "CalibrationReport": ["backend", "converged", "iterations", "events", "events_gated_out",
                          "max_abs_change", "moved", "solve_seconds"],
    "ChangedEntry": None,
    "CorruptionResult": ["description", "changed"],
    "DataSummary": None,
    "EntryChange": None,
    "EpisodeStats": ["episode", "env", "map_index", "length", "terminated", "truncated",
                     "safe_coverage", "violations", "j_risk", "aborted_agents"],
    "EventLog": ["lines_read", "bad_lines", "bad_by_kind"],
    "Failure": None,
    "FmeaRow": None,
    "ObjectiveValue": None,
    "OnlineCalibrator": ["size", "capacity", "total_added"],
    "PathAttribution": None,
    "Posterior": None,
    "RowDistances": None,
    "TableDistance": None,
}


def _value(v):
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.4g}"
    if isinstance(v, np.ndarray):
        if v.size <= 8:
            return np.array2string(v, precision=4, separator=", ")
        return f"array(shape={v.shape}, dtype={v.dtype})"
    if isinstance(v, (list, tuple)) and len(v) > 6:
        return f"[{len(v)} items]"
    return repr(v)


def _fields(cls, names):
    if names is not None:
        return names
    return [k for k, v in vars(cls).items() if isinstance(v, property) and not k.startswith("_")]


def _make_repr(cls, names):
    fields = _fields(cls, names)

    def __repr__(self):
        parts = []
        for name in fields:
            try:
                parts.append(f"{name}={_value(getattr(self, name))}")
            except (RuntimeError, ValueError):  # not readable in this state
                continue
        extra = ""
        if cls.__name__ == "EventLog":
            extra = f"{len(self.events)} events, "
        return f"{cls.__name__}({extra}{', '.join(parts)})"

    return __repr__


def _env_repr(self):
    try:
        layout = self.layout
    except RuntimeError:
        return f"<fmeanet.{type(self).__name__} closed>"
    size = f"{layout['width']}x{layout['height']}, {layout['num_agents']} agents"
    if isinstance(self, _c.VecEnv):
        return f"<fmeanet.VecEnv {self.num_envs} envs of {size}>"
    try:
        episode = f", t = {self.t}, safe coverage {100 * self.safe_coverage:.1f}%"
    except RuntimeError:
        episode = ", before reset()"
    return f"<fmeanet.World {size}{episode}>"


def install():
    for name, fields in FIELDS.items():
        cls = getattr(_c, name)
        cls.__repr__ = _make_repr(cls, fields)
    _c.VecEnv.__repr__ = _env_repr
    _c.World.__repr__ = _env_repr
