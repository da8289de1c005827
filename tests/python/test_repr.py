"""Every result object prints as what it holds (`PathAttribution(cause=2, ...)`), never as
`<fmeanet._fmeanet.PathAttribution object at 0x...>`."""
import numpy as np

import fmeanet
from fmeanet import _repr

TRUE = fmeanet.Graph.preset("paper-true").tables()


def instances():
    """One object of every class _repr formats, made the way a user makes them."""
    events = fmeanet.simulate_events(TRUE, 300, seed=1)
    graph, report = fmeanet.calibrate(fmeanet.Graph.preset("paper-misspecified"), events,
                                      reference=TRUE)
    world = fmeanet.World({"width": 10, "height": 10, "num_agents": 3, "r_obs": 2,
                           "event_probability": 0.9, "density": 0.3})
    step = world.reset(1)
    for _ in range(40):
        step = world.step(np.full(3, 1))
        if step["failures"] or world.done:
            break
    corrupted = fmeanet.corrupt(TRUE, "severity", seed=1)
    return {
        "AgentInfo": step["infos"][0],
        "Beliefs": fmeanet.forward(TRUE, np.full(6, 1 / 6)),
        "CalibrationReport": report,
        "ChangedEntry": corrupted.changed[0],
        "CorruptionResult": corrupted,
        "DataSummary": report.data,
        "EntryChange": report.moved[0] if report.moved else None,
        "EpisodeStats": world.stats(),
        "EventLog": fmeanet.parse_event_log(
            "".join(fmeanet.format_event(TRUE, e) + "\n" for e in events[:5]), TRUE),
        "Failure": step["failures"][0] if step["failures"] else None,
        "FmeaRow": fmeanet.fmea_ranking(TRUE)[0],
        "ObjectiveValue": report.objective,
        "OnlineCalibrator": fmeanet.OnlineCalibrator(TRUE),
        "PathAttribution": fmeanet.attribute_risk(TRUE, np.full(6, 1 / 6))[0],
        "Posterior": fmeanet.cause_given_effect(TRUE, np.full(6, 1 / 6), 0),
        "RowDistances": report.to_reference.cm,
        "TableDistance": report.to_reference,
    }


def test_every_result_object_has_a_readable_repr():
    objects = instances()
    assert set(objects) == set(_repr.FIELDS)
    for name, obj in objects.items():
        if obj is None:  # this seed's episode had no failure / no moved entry: make sure below
            continue
        text = repr(obj)
        assert text.startswith(name + "("), text
        assert "object at 0x" not in text and len(text) < 2000, text
    assert objects["Failure"] is not None and objects["EntryChange"] is not None
    p = objects["PathAttribution"]
    assert repr(p) == (f"PathAttribution(cause={p.cause}, mode={p.mode}, effect={p.effect}, "
                       f"probability={p.probability:.4g}, contribution={p.contribution:.4g}, "
                       f"share={p.share:.4g})")
    # Large arrays are summarized, small ones shown.
    many = fmeanet.forward(TRUE, np.full((1000, 6), 1 / 6))
    assert "mode_belief=array(shape=(1000, 5), dtype=" in repr(many)
    assert "risk=[0.4054]" in repr(objects["Beliefs"])


def test_envs_say_what_they_are_and_in_which_state():
    vec = fmeanet.VecEnv({"width": 10, "height": 10, "num_agents": 3, "r_obs": 2}, 4, 1)
    assert repr(vec) == "<fmeanet.VecEnv 4 envs of 10x10, 3 agents>"
    vec.close()
    assert repr(vec) == "<fmeanet.VecEnv closed>"
    world = fmeanet.World({"width": 10, "height": 10, "num_agents": 3, "r_obs": 2})
    assert repr(world) == "<fmeanet.World 10x10, 3 agents, before reset()>"
    world.reset(0)
    assert repr(world).startswith("<fmeanet.World 10x10, 3 agents, t = 0, safe coverage ")
