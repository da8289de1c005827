"""Every entry point validates like its siblings and nothing crashes or returns garbage (issue 30):
one validator per argument kind (beliefs, distributions, indices, actions, tolerances, table-shaped
arrays, worksheet rows), messages that name the argument, what was received and what was expected,
objects that are not thread-safe raising RuntimeError for a second thread instead of crashing, and
closed envs refusing to step."""
import re
import threading
import time

import numpy as np
import pytest

import fmeanet
from fmeanet.env import parallel_env

TRUE = fmeanet.Graph.preset("paper-true").tables()
PRIOR = fmeanet.Graph.preset("paper-misspecified").tables()
BUSY = "is being used by another thread; it is not thread-safe, use one per thread"
SMALL = {"width": 10, "height": 10, "num_agents": 3, "r_obs": 2, "t_max": 60}


def rover():
    """2 causes x 2 modes x 2 effects, smaller than the paper's 6 x 5 x 4."""
    g = fmeanet.Graph("rover")
    slip, stall = g.mode("slip"), g.mode("stall")
    delay, damage = g.effect("delay", 0.05), g.effect("damage", 1.0)
    g.cause("slippery_terrain").leads_to(slip, 0.7).leads_to(stall, 0.3)
    g.cause("loose_gravel").leads_to(slip, 0.2).leads_to(stall, 0.8)
    slip.leads_to(delay, 1.0)
    stall.leads_to(delay, 0.4).leads_to(damage, 0.6)
    return g.tables()


def message(call):
    with pytest.raises(ValueError) as e:
        call()
    return str(e.value)


# ---- Threads: a second thread's call raises RuntimeError, never crashes ----

def hammer(calls, seconds=20.0, enough=3):
    """Runs every call of `calls` in its own thread, repeatedly, all starting together, until the
    threads saw `enough` busy errors between them, one raised anything else, or `seconds` passed.
    Each call must succeed or raise the busy RuntimeError; returns (successes, busy errors, other
    exceptions)."""
    barrier = threading.Barrier(len(calls))
    stop = threading.Event()
    lock = threading.Lock()
    totals = {"ok": 0, "busy": 0, "other": []}
    deadline = time.monotonic() + seconds

    def run(call):
        barrier.wait()
        while not stop.is_set() and time.monotonic() < deadline:
            try:
                call()
                outcome = "ok"
            except RuntimeError as e:
                outcome = "busy" if BUSY in str(e) else e
            except Exception as e:  # noqa: BLE001 - reported by the caller
                outcome = e
            with lock:
                if isinstance(outcome, str):
                    totals[outcome] += 1
                else:
                    totals["other"].append(outcome)
                if totals["other"] or totals["busy"] >= enough:
                    stop.set()

    threads = [threading.Thread(target=run, args=(c,)) for c in calls]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return totals["ok"], totals["busy"], totals["other"]


def test_two_threads_in_one_online_calibrator_update():
    # update() releases the GIL (test_gil.py), so the other thread enters update() while the first
    # is still in it: before the busy flag that was a data race inside the C++ solver (a crash).
    online = fmeanet.OnlineCalibrator(PRIOR)
    online.add(fmeanet.simulate_events(TRUE, 20000, seed=11, mode_accuracy=0.8))
    ok, busy, other = hammer([online.update, online.update])
    assert other == []
    assert ok > 0 and busy > 0, (ok, busy)
    assert online.tables.check() == ""
    # The calibrator still works after the refusals, from one thread.
    assert online.update().max_change_from_start <= 0.02 + 1e-12


def test_every_online_calibrator_method_refuses_during_an_update():
    online = fmeanet.OnlineCalibrator(PRIOR)
    events = fmeanet.simulate_events(TRUE, 200, seed=3)
    online.add(fmeanet.simulate_events(TRUE, 20000, seed=11, mode_accuracy=0.8))
    calls = [lambda: online.tables, lambda: len(online), lambda: online.add(events[:1]),
             online.buffered_events, lambda: online.set_tables(PRIOR), online.update]
    for call in calls:
        ok, busy, other = hammer([online.update, call])
        assert other == [] and busy > 0, (call, ok, busy, other)


def test_two_threads_stepping_one_vec_env():
    env = fmeanet.VecEnv(SMALL, 64, 1)
    actions = np.random.default_rng(0).integers(0, 5, (64, 3), dtype=np.int32)
    ok, busy, other = hammer([lambda: env.step(actions), lambda: env.step(actions)])
    assert other == [] and ok > 0 and busy > 0, (ok, busy, other)
    before = env.total_env_steps
    env.step(actions)
    assert env.total_env_steps == before + 64
    # Reads of the C++ state during a step are refused too (the views are plain arrays).
    ok, busy, other = hammer([lambda: env.step(actions), env.events, env.save_state])
    assert other == [] and busy > 0


def test_two_threads_stepping_one_world():
    # t_max far away and agents that stay: the episode does not end during the test.
    world = fmeanet.World(dict(SMALL, width=30, height=30, num_agents=8, t_max=100000))
    world.reset(1)
    stay = np.full(8, 4, dtype=np.int32)
    ok, busy, other = hammer([lambda: world.step(stay), lambda: world.step(stay)])
    assert other == [] and ok > 0 and busy > 0, (ok, busy, other)
    assert world.t == ok


def test_separate_objects_in_separate_threads_are_fine():
    """The rule is one object per thread, not one thread: two calibrators update side by side."""
    events = fmeanet.simulate_events(TRUE, 5000, seed=2)
    a, b = fmeanet.OnlineCalibrator(PRIOR), fmeanet.OnlineCalibrator(PRIOR)
    a.add(events)
    b.add(events)
    ok, busy, other = hammer([a.update, b.update], seconds=0.5)
    assert other == [] and busy == 0 and ok > 0


def test_online_tables_are_a_copy_not_a_view_that_changes():
    online = fmeanet.OnlineCalibrator(PRIOR)
    online.add(fmeanet.simulate_events(TRUE, 2000, seed=4))
    before = online.tables
    w_cm = before.w_cm.copy()
    online.update()
    np.testing.assert_array_equal(before.w_cm, w_cm)  # what the caller holds did not move
    assert not np.array_equal(online.tables.w_cm, w_cm)  # the calibrator's tables did


# ---- Beliefs and distributions: one validator, the same refusals everywhere ----

def takes_a_belief(t):
    """Every entry point that takes one belief (a distribution over the causes), by name."""
    return {
        "forward": lambda b: fmeanet.forward(t, b),
        "risk_gradient": lambda b: fmeanet.risk_gradient(t, b),
        "attribute_risk": lambda b: fmeanet.attribute_risk(t, b),
        "cause_given_mode": lambda b: fmeanet.cause_given_mode(t, b, 0),
        "cause_given_effect": lambda b: fmeanet.cause_given_effect(t, b, 0),
        "mode_given_effect": lambda b: fmeanet.mode_given_effect(t, b, 0),
        "fmea_ranking": lambda b: fmeanet.fmea_ranking(t, b),
    }


def bad_beliefs(k):
    """(belief, text its refusal must contain) for k causes."""
    uniform = np.full(k, 1.0 / k)
    with_value = lambda v: np.concatenate([[v], uniform[1:]])  # noqa: E731
    return [
        (with_value(np.nan), "[0] = nan, expected a finite probability >= 0"),
        (with_value(np.inf), "[0] = inf, expected a finite probability >= 0"),
        (with_value(-0.5), "[0] = -0.5, expected a finite probability >= 0"),
        # A tiny negative entry is named as it is, not as -0.000000.
        (with_value(-1e-9), "[0] = -1e-09, expected a finite probability >= 0"),
        (uniform * 2, "sums to 2, expected 1 (within 1e-06)"),
        (np.full(k + 1, 1.0 / (k + 1)), f"expected shape ({k},), got ({k + 1},)"),
        ("uniform", "of numbers, got 'uniform' (str)"),
        (np.array([str(x) for x in uniform]), "of numbers, got an array of dtype <U"),
    ]


@pytest.mark.parametrize("tables", [rover(), TRUE], ids=["2x2x2", "6x5x4"])
def test_every_belief_argument_refuses_the_same_values(tables):
    k = tables.num_causes
    for belief, expected in bad_beliefs(k):
        texts = {}
        for name, call in takes_a_belief(tables).items():
            # A batch may be (n, k) too; else one validator: the same words, up to the name.
            text = message(lambda: call(belief)).replace(f"(n, {k}) or ", "")
            assert expected in text, (name, text)
            texts[name] = text.replace("cause_prior", "cause_belief")
        assert len(set(texts.values())) == 1, texts
    good = np.full(k, 1.0 / k)
    for call in takes_a_belief(tables).values():
        call(good)


def test_batched_beliefs_name_the_row():
    b = np.full((5, 6), 1 / 6)
    b[3, 2] = np.nan
    for f in (fmeanet.forward, fmeanet.risk_gradient):
        assert "cause_belief[3, 2] = nan" in message(lambda: f(TRUE, b))
    b[3, 2] = 1 / 6 + 0.1
    for f in (fmeanet.forward, fmeanet.risk_gradient):
        assert "cause_belief row 3 sums to" in message(lambda: f(TRUE, b))
    # An empty batch is a batch.
    assert fmeanet.forward(TRUE, np.zeros((0, 6))).risk.shape == (0,)


def test_cause_weights_are_weights():
    assert len(fmeanet.simulate_events(TRUE, 5, cause_weights=np.arange(6.0))) == 5
    for weights, expected in [(np.full(6, np.nan), "cause_weights[0] = nan, expected a finite "
                                                   "weight >= 0"),
                              (np.zeros(6), "cause_weights sums to 0, expected a positive sum"),
                              (np.ones(5), "cause_weights: expected shape (6,), got (5,)")]:
        assert expected in message(lambda: fmeanet.simulate_events(TRUE, 5,
                                                                   cause_weights=weights))


def test_table_arrays_name_what_they_got():
    t = rover()
    assert "w_me: expected shape (2, 2), got (2, 3)" in message(
        lambda: t.replace(w_me=np.ones((2, 3)) / 3))
    assert "severity: expected an array of shape (2,) of numbers, got 'high' (str)" in message(
        lambda: t.replace(severity="high"))
    assert "tables: " in message(lambda: t.replace(severity=np.array([np.nan, 1.0])))
    np.testing.assert_array_equal(t.replace(severity=[0.5, 1.0]).severity, [0.5, 1.0])


# ---- Worksheet rows of other tables ----

def test_format_ranking_refuses_rows_of_other_tables():
    big, small = TRUE, rover()
    text = message(lambda: fmeanet.format_ranking(small, fmeanet.fmea_ranking(big), 5))
    assert "rows[0]." in text and "expected 0..1" in text and "'rover'" in text
    # Rows that fit the tables are fine, whichever tables made them.
    assert "slippery_terrain" in fmeanet.format_ranking(big, fmeanet.fmea_ranking(small), 5)
    assert fmeanet.format_ranking(big, fmeanet.fmea_ranking(big), 3).count("\n") == 5


# ---- Indices: ints only, in range, the value named ----

@pytest.mark.parametrize("value,expected", [
    (1.5, "= 1.5 (float), expected"), (2.0, "= 2.0 (float), expected"),
    (True, "= True (bool), expected"), ("1", "= '1' (str), expected"),
    (99, "= 99, expected"), (-1, "= -1, expected"), (2**70, "= 1180591620717411303424, expected"),
])
def test_index_arguments(value, expected):
    env = fmeanet.VecEnv(SMALL, 2, 0)
    world = fmeanet.World(SMALL)
    calls = {
        "mode": lambda: fmeanet.cause_given_mode(TRUE, np.full(6, 1 / 6), value),
        "effect": lambda: fmeanet.cause_given_effect(TRUE, np.full(6, 1 / 6), value),
        "env": lambda: env.agent_infos(value),
        "env ": lambda: env.render_ascii(value),
        "map_index": lambda: world.reset(1, value),
    }
    if value == "1":  # a str names a mode or effect: an unknown id
        del calls["mode"], calls["effect"]
    for name, call in calls.items():
        text = message(call)
        assert text.startswith(name.strip() + " " + expected), text
    assert fmeanet.cause_given_mode(TRUE, np.full(6, 1 / 6), np.int64(2)).ok
    assert len(env.agent_infos(np.int32(1))) == 3


def test_ids_and_counts():
    prior = np.full(6, 1 / 6)
    assert "unknown effect 'fire', expected one of " + ", ".join(TRUE.effect_ids) in message(
        lambda: fmeanet.cause_given_effect(TRUE, prior, "fire"))
    env = fmeanet.VecEnv(SMALL, 2, 0)
    assert "episode = -1, expected an integer >= 0" in message(lambda: env.episode_seed(-1))
    assert env.episode_seed(np.int64(3)) == env.episode_seed(3)


# ---- Tolerances and digits ----

@pytest.mark.parametrize("bad", [float("nan"), -1.0, float("inf"), 1.0])
def test_tolerances_are_finite_and_in_zero_one(bad):
    text = TRUE.to_graph().to_json()
    line = '{"cause": "%s"}\n' % TRUE.cause_ids[0]
    calls = {
        "row_sum_tolerance": lambda: fmeanet.Graph.parse(text).validate(bad),
        "tol": lambda: TRUE.check(bad),
        "belief_tolerance": lambda: fmeanet.parse_event_log(line, TRUE, belief_tolerance=bad),
    }
    for name, call in calls.items():
        shown = {"nan": "nan", "-1.0": "-1", "inf": "inf", "1.0": "1"}[repr(bad)]
        assert message(call) == f"{name} = {shown}, expected a finite number in [0, 1)"


def test_precision_of_to_text():
    # A negative precision once made a column width of 2**64 - 1 (a hang); 400 an empty cell.
    for bad in (-4, 18, 400):
        assert message(lambda: TRUE.to_text(bad)) == \
            f"precision = {bad}, expected 0..17 digits after the decimal point"
    assert "0.70" in rover().to_text(2)


# ---- Calibration options and event arrays name the value and type ----

def test_option_types():
    for options, expected in [
        ({"max_iterations": 2.5}, "calibration option max_iterations: expected an int, got 2.5 "
                                  "(float)"),
        ({"prior_strength": True}, "calibration option prior_strength: expected a number, got "
                                   "True (bool)"),
        ({"weight_by_confidence": 1}, "calibration option weight_by_confidence: expected a bool, "
                                      "got 1 (int)"),
        ({"tau_conf": "high"}, "calibration option tau_conf: expected a number, got 'high' "
                               "(str)"),
    ]:
        assert message(lambda: fmeanet.calibrate(PRIOR, [], **options)) == expected
        assert message(lambda: fmeanet.OnlineCalibrator(PRIOR, **options)) == expected
    _, report = fmeanet.calibrate(PRIOR, fmeanet.simulate_events(TRUE, 50, seed=1),
                                  max_iterations=np.int64(5), prior_strength=2)
    assert report.json["options"]["max_iterations"] == 5


def test_event_arrays_name_the_value():
    # A uint64 2**64 - 1 once wrapped to -1 in the message (and in the value).
    text = message(lambda: fmeanet.calibrate(
        PRIOR, {"cause": np.array([2**64 - 1], dtype=np.uint64)}))
    assert text == 'events["cause"][0] = 18446744073709551615, expected an index or -1'
    assert message(lambda: fmeanet.calibrate(PRIOR, {"cause": np.zeros(2)})) == \
        'events["cause"]: expected a 1-D integer array, got an array of dtype float64 and shape (2,)'
    assert 'got an array of dtype int64 and shape (3,)' in message(lambda: fmeanet.calibrate(
        PRIOR, {"cause": np.array([0, 1]), "mode": np.array([0, 1, 2])}))
    assert "events: list elements must be dicts or fmeanet.Event, got 3 (int)" in message(
        lambda: fmeanet.calibrate(PRIOR, [3]))


# ---- Actions ----

CANDIDATES = [0, 4, np.int64(3), np.int32(1), np.array(2), 1.5, 2.0, np.float64(1.0), "1", None,
              2**40, -1, 5, np.array([1, 2]), [1]]


def test_parallel_env_steps_exactly_what_the_action_space_contains():
    env = parallel_env(**SMALL)
    space = env.action_space("agent_0")
    for action in CANDIDATES:
        env.reset(seed=1)
        actions = {a: 4 for a in env.agents}
        actions["agent_0"] = action
        if space.contains(action):
            env.step(actions)
            assert env.world.t == 1
        else:
            text = message(lambda: env.step(actions))
            assert text.startswith(f"actions['agent_0'] = {action!r} ({type(action).__name__}), "
                                   "expected 0..4, an integer"), text
            assert env.world.t == 0  # nothing was stepped
    # 1.5 is not stepped as 1.
    env.reset(seed=1)
    assert "= 1.5 (float)" in message(lambda: env.step({a: 1.5 for a in env.agents}))


def test_parallel_env_argument_types():
    env = parallel_env(**SMALL)
    assert message(lambda: env.reset(seed=1.7)) == \
        "seed = 1.7 (float), expected an integer 0..2**64-1 or None"
    assert "seed = -1 (int)" in message(lambda: env.reset(seed=-1))
    assert "options = [1] (list), expected a dict" in message(lambda: env.reset(options=[1]))
    env.reset(seed=np.uint64(2**64 - 1))
    assert "actions = [1, 2, 3] (list), expected a dict" in message(lambda: env.step([1, 2, 3]))


@pytest.mark.parametrize("make", ["VecEnv", "World"])
def test_bound_steps_refuse_float_and_wrapped_actions(make):
    if make == "VecEnv":
        env = fmeanet.VecEnv(SMALL, 1, 0)
    else:
        env = fmeanet.World(SMALL)
        env.reset(1)
    # Floats are refused even when integral, as Discrete.contains refuses them; the value is named.
    assert message(lambda: env.step(np.array([1.5, 0, 0]))) == (
        "actions: expected an integer array (values 0..4), got an array of dtype float64 and "
        "shape (3,) (element 0 = 1.5)")
    assert "got an array of dtype float32" in message(
        lambda: env.step(np.zeros(3, dtype=np.float32)))
    assert "got an array of dtype bool" in message(lambda: env.step(np.zeros(3, dtype=bool)))
    assert "got None (NoneType)" in message(lambda: env.step(None))
    # An unsigned value is named as it is, not wrapped to -1.
    assert message(lambda: env.step(np.full(3, 2**64 - 1, dtype=np.uint64))) == (
        "actions: element 0 = 18446744073709551615, expected 0..4 (up, down, left, right, stay)")
    # What NumPy makes an integer array of is one: a list, a non-contiguous or big-endian array.
    env.step([4, 4, 4])
    env.step(np.full((3, 2), 4, dtype=np.int32)[:, 0])
    env.step(np.full(3, 4, dtype=">i4"))


# ---- Closed envs and worlds before reset ----

def test_a_closed_parallel_env_refuses_everything():
    env = parallel_env(render_mode="ansi", **SMALL)
    env.reset(seed=1)
    env.close()
    env.close()  # twice is fine
    assert env.agents == []
    for name, call in [("step", lambda: env.step({})), ("reset", lambda: env.reset(seed=1)),
                       ("state", env.state), ("render", env.render)]:
        with pytest.raises(RuntimeError, match=rf"{name}\(\) after close\(\)"):
            call()


def test_a_closed_vec_env_refuses_everything_but_its_old_views_stay():
    env = fmeanet.VecEnv(SMALL, 2, 0)
    env.step(np.zeros((2, 3), dtype=np.int32))
    rewards = env.rewards
    before = rewards.copy()
    env.close()
    env.close()
    for name, call in [("step", lambda: env.step(np.zeros((2, 3), dtype=np.int32))),
                       ("reset", env.reset), ("load_state", lambda: env.load_state(b"")),
                       ("num_envs", lambda: env.num_envs), ("events", env.events)]:
        with pytest.raises(RuntimeError, match=rf"VecEnv\.{name}: this VecEnv is closed"):
            call()
    assert env.rewards is None
    np.testing.assert_array_equal(rewards, before)  # the C++ buffer lives while the view does


def test_a_closed_world_refuses_everything():
    world = fmeanet.World(SMALL)
    world.reset(1)
    world.close()
    for name, call in [("step", lambda: world.step(np.zeros(3, dtype=np.int32))),
                       ("reset", lambda: world.reset(1)), ("state", world.state),
                       ("layout", lambda: world.layout)]:
        with pytest.raises(RuntimeError, match=rf"World\.{name}: this World is closed"):
            call()


def test_a_world_before_reset_describes_no_episode():
    world = fmeanet.World(SMALL)
    for name, call in [("World.state()", world.state), ("World.stats()", world.stats),
                       ("World.render_ascii()", world.render_ascii),
                       ("World.t", lambda: world.t), ("World.done", lambda: world.done)]:
        with pytest.raises(RuntimeError, match=re.escape(f"{name} before reset(): call reset")):
            call()
    with pytest.raises(RuntimeError, match=r"step\(\) before reset\(\)"):
        world.step(np.zeros(3, dtype=np.int32))
    assert world.layout["num_agents"] == 3 and world.num_maps >= 1
    world.reset(1)
    assert world.t == 0 and world.state()[0].shape[0] == world.layout["state_channels"]
    # stats() is a copy: it does not change under the caller as the world steps.
    stats = world.stats()
    world.step(np.zeros(3, dtype=np.int32))
    assert stats.length == 0 and world.stats().length == 1
