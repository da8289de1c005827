"""fmeanet: differentiable FMEA semantics, their calibration, and the hazardous coverage world.

Python bindings (pybind11) of the C++ libraries fmea::semantics, fmea::solvers and fmea::env;
see docs/python.md. Everything here is the C++ code; `fmeanet.env` adds a PettingZoo-style
ParallelEnv wrapper around `World`.
"""
from ._fmeanet import (  # noqa: F401
    AgentInfo,
    Beliefs,
    CalibrationReport,
    ChangedEntry,
    CorruptionResult,
    DataSummary,
    EntryChange,
    EnvConfig,
    EpisodeStats,
    Event,
    EventLog,
    Failure,
    FmeaRow,
    Graph,
    GraphError,
    Node,
    ObjectiveValue,
    OnlineCalibrator,
    PathAttribution,
    Posterior,
    RowDistances,
    TableDistance,
    Tables,
    VecEnv,
    World,
    attribute_risk,
    calibrate,
    cause_given_effect,
    cause_given_mode,
    corrupt,
    distance,
    fmea_ranking,
    gated_accuracy,
    format_event,
    format_ranking,
    forward,
    load_event_log,
    mode_given_effect,
    parse_event_log,
    preset_names,
    risk_gradient,
    save_event_log,
    simulate_events,
)
from . import _repr
from . import env  # noqa: F401

_repr.install()

__version__ = "0.1.0"
