"""fmeanet.env against the checks of the ecosystem it plugs into.

PettingZoo's own `parallel_api_test`, `parallel_seed_test`, `api_test` (through `parallel_to_aec`)
and `render_test` run when `pettingzoo` is importable (skipped with a message otherwise: Debian 12
has no package of it). Because CI has no PettingZoo, every check those tests make of a
ParallelEnv is restated here, written anew and stricter where theirs only warn: a live agent
missing from a dict, or a dead one present, fails here.
"""
import math
import warnings

import numpy as np
import pytest

import fmeanet
from fmeanet.env import parallel_env

# Agents abort often (paper-true's abort effect) while their teammates go on; short episodes.
BUSY = {"width": 10, "height": 10, "num_agents": 4, "r_obs": 2, "t_max": 60, "density": 0.3,
        "event_probability": 0.9}


def _seed_spaces(env, seed):
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(seed + i)
        env.observation_space(agent).seed(seed + i)


# ---- reset options: unknown keys are ignored with a warning, known ones still checked ----

def test_unknown_reset_options_warn_once_per_key_and_change_nothing():
    env, plain = parallel_env(**BUSY), parallel_env(**BUSY)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obs, _ = env.reset(seed=0, options={"options": 1})
        env.reset(seed=0, options={"options": 2, "render": True})
        env.reset(seed=0, options={"options": 3, "render": False})
    messages = [str(w.message) for w in caught]
    assert messages == [
        "reset options: ignoring 'options', which fmeanet.env does not know (it knows map_index)",
        "reset options: ignoring 'render', which fmeanet.env does not know (it knows map_index)"]
    assert all(w.category is UserWarning for w in caught)
    assert caught[0].filename == __file__  # points at the caller's line
    reference, _ = plain.reset(seed=0)
    for agent in env.agents:  # the ignored options changed nothing
        np.testing.assert_array_equal(obs[agent]["view"], reference[agent]["view"])
    # A known option with a wrong value, and options that are not a dict, are still refused.
    with pytest.raises(ValueError, match="map_index"):
        env.reset(seed=1, options={"map_index": 99, "options": 1})
    with pytest.raises(ValueError, match=r"options = \[1\] \(list\), expected a dict"):
        env.reset(options=[1])


# ---- PettingZoo's parallel_api_test, restated ----

def test_parallel_api_checks():
    env = parallel_env(**BUSY)
    assert env.unwrapped is env
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env.reset(seed=0, options={"options": 1})  # reset takes seed and options
    _seed_spaces(env, 11)
    finished_episodes = 0
    for _ in range(3):
        obs, infos = env.reset()
        assert isinstance(obs, dict) and isinstance(infos, dict)
        assert set(obs) == set(infos) == set(env.agents) == set(env.possible_agents)
        live, finished = set(env.agents), set()
        for _ in range(1000):
            actions = {a: env.action_space(a).sample() for a in env.agents}
            results = env.step(actions)
            assert len(results) == 5
            for d in results:
                assert isinstance(d, dict)
                assert set(d) == live, "every live agent, and no other, in every dict"
            obs, rewards, terminations, truncations, infos = results
            for a in live:
                assert isinstance(rewards[a], float) and math.isfinite(rewards[a])
                assert isinstance(terminations[a], bool) and isinstance(truncations[a], bool)
                assert isinstance(infos[a], dict)
            for a in env.agents:
                assert a not in finished, "an agent cannot come back once out"
                assert env.observation_space(a) is env.observation_space(a)
                assert env.action_space(a) is env.action_space(a)
                assert env.observation_space(a).contains(obs[a])
            assert set(env.agents) <= set(env.possible_agents)
            assert env.num_agents == len(env.agents) and isinstance(env.num_agents, int)
            gone = {a for a in live if terminations[a] or truncations[a]}
            finished |= gone
            live -= gone
            assert set(env.agents) == live
            if not env.agents:
                assert finished == set(env.possible_agents)
                finished_episodes += 1
                break
    assert finished_episodes == 3
    env.close()


def test_observations_pass_the_api_tests_observation_checks():
    """api_test's test_observation: numeric NumPy arrays, no NaN, at most 3 dimensions, the same
    class, shape and dtype for every agent, not all zeros."""
    env = parallel_env(**BUSY)
    obs, _ = env.reset(seed=2)
    first = obs["agent_0"]
    for agent, o in obs.items():
        assert set(o) == {"view", "features"}
        for key, array in o.items():
            assert isinstance(array, np.ndarray) and array.dtype.kind == "f"
            assert not np.isnan(array).any() and array.ndim <= 3
            assert array.shape == first[key].shape and array.dtype == first[key].dtype
        assert o["view"].any()
        assert env.observation_space(agent) == env.observation_space("agent_0")
        assert env.action_space(agent) == env.action_space("agent_0")


# ---- PettingZoo's parallel_seed_test, restated over whole episodes ----

def _play(env, seed, steps):
    """(observations, rewards, terminations, truncations, infos) of `steps` steps from
    reset(seed), actions from action spaces seeded from `seed`; resets between episodes."""
    record = []
    obs, infos = env.reset(seed=seed)
    _seed_spaces(env, seed)
    record.append((obs, infos))
    for _ in range(steps):
        if not env.agents:
            record.append(env.reset())
            continue
        record.append(env.step({a: env.action_space(a).sample() for a in env.agents}))
    return record


def _equal(x, y):
    if isinstance(x, dict):
        return isinstance(y, dict) and x.keys() == y.keys() and all(_equal(x[k], y[k]) for k in x)
    if isinstance(x, (list, tuple)):
        return len(x) == len(y) and all(_equal(a, b) for a, b in zip(x, y))
    if isinstance(x, np.ndarray):
        return isinstance(y, np.ndarray) and x.dtype == y.dtype and np.array_equal(x, y)
    return type(x) is type(y) and x == y


def test_same_seed_same_episodes_and_another_seed_others():
    a = _play(parallel_env(**BUSY), 42, 300)
    b = _play(parallel_env(**BUSY), 42, 300)
    assert _equal(a, b)  # observations, rewards, flags and infos (events included)
    assert sum(len(step) == 2 for step in a) >= 3  # several episodes, resets without a seed
    assert sum(bool(info["events"]) for step in a[1:] if len(step) == 5
               for info in step[4].values()) > 0  # the events were compared, not just []
    assert not _equal(a, _play(parallel_env(**BUSY), 43, 300))


# ---- render_test, restated; the rgb_array frames ----

def test_every_render_mode_returns_its_type():
    assert parallel_env().metadata["render_modes"] == ["rgb_array", "ansi", "human"]
    assert parallel_env().metadata["render_fps"] == 4
    for mode in parallel_env().metadata["render_modes"]:
        env = parallel_env(render_mode=mode, **BUSY)
        env.reset(seed=0)
        for _ in range(5):
            if env.agents:
                env.step({a: 0 for a in env.agents})
        frame = env.render()
        if mode == "rgb_array":
            assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
            assert frame.ndim == 3 and frame.shape[2] == 3
        elif mode == "ansi":
            assert isinstance(frame, str) and frame
        else:
            assert frame is None
        env.close()
    assert parallel_env(**BUSY).render() is None  # no render_mode: nothing drawn
    with pytest.raises(ValueError, match="render_mode = 'video', expected None or one of "
                                         "'rgb_array', 'ansi', 'human'"):
        parallel_env(render_mode="video")


def test_rgb_frames_draw_the_trails_and_match_the_vec_env_drawing():
    vec = fmeanet.VecEnv(BUSY, 1, 5)
    env = parallel_env(render_mode="rgb_array", **BUSY)
    env.reset(seed=vec.episode_seed(0), options={"map_index": 0})
    start = env.render()
    # At the start every trail is one cell: the same scene as the VecEnv's world.
    np.testing.assert_array_equal(start, vec.render_rgb(0))
    assert start.shape[1] >= 24 + BUSY["width"] * 28  # map (28 px a cell) and the legend
    assert len(np.unique(start.reshape(-1, 3), axis=0)) > 10  # a drawing, not a blank page
    for _ in range(6):
        env.step({a: 1 for a in env.agents})  # down: trails from the start cells
    moved = env.render()
    assert moved.shape == start.shape and not np.array_equal(moved, start)
    again = env.render()
    assert again is not moved and np.array_equal(again, moved)
    moved[:] = 0  # each frame is the caller's own array
    np.testing.assert_array_equal(env.render(), again)
    # World.render_rgb's options: smaller cells, no legend.
    small = env.world.render_rgb(cell_size=10, legend=False)
    assert small.shape[:2] == (24 + BUSY["height"] * 10, 24 + BUSY["width"] * 10)
    with pytest.raises(ValueError, match="cell_size = 1, expected 2..400"):
        env.world.render_rgb(cell_size=1)


# ---- safety-gymnasium's 6-tuple ----

def test_costs_tuple_gives_safety_gymnasiums_step():
    five, six = parallel_env(**BUSY), parallel_env(costs="tuple", **BUSY)
    five.reset(seed=3)
    six.reset(seed=3)
    rng = np.random.default_rng(0)
    seen_cost = 0.0
    while five.agents:
        actions = {a: int(rng.integers(5)) for a in five.agents}
        o5, r5, te5, tr5, i5 = five.step(actions)
        o6, r6, c6, te6, tr6, i6 = six.step(actions)
        assert _equal((o5, r5, te5, tr5, i5), (o6, r6, te6, tr6, i6))
        assert c6 == {a: i6[a]["cost"] for a in i6}
        seen_cost += sum(c6.values())
    assert seen_cost > 0
    with pytest.raises(ValueError, match="costs = 'dict', expected 'infos'"):
        parallel_env(costs="dict")


# ---- PettingZoo's own tests, when it is installed ----

def test_pettingzoos_own_tests():
    pytest.importorskip("pettingzoo", reason="pettingzoo is not importable (Debian 12 has no "
                        "package); its checks are restated in this file")
    from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test
    from pettingzoo.utils.conversions import parallel_to_aec

    from fmeanet import spaces
    assert spaces.USING_GYMNASIUM  # pettingzoo needs gymnasium: its spaces are used
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the options warning; api_test's advice on Dict spaces
        parallel_api_test(parallel_env(**BUSY), num_cycles=1000)
        parallel_seed_test(lambda: parallel_env(**BUSY))
        api_test(parallel_to_aec(parallel_env(**BUSY)), num_cycles=1000)
        render_test(lambda render_mode=None: parallel_to_aec(
            parallel_env(render_mode=render_mode, **BUSY)))
