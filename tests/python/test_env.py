"""fmeanet.EnvConfig, VecEnv and World: zero-copy views, determinism against C++, errors."""
import hashlib
import json
import struct

import numpy as np
import pytest

import fmeanet
from conftest import run

SMALL = {"width": 10, "height": 10, "num_agents": 3, "r_obs": 2, "t_max": 60, "density": 0.25,
         "event_probability": 0.6, "observation_noise": 0.05, "actuation_noise": 0.05,
         "num_maps": 3}
BUFFERS = ["observations", "features", "next_cell_classes", "rewards", "costs", "violations",
           "alive", "state_grid", "state_features", "done", "terminated", "truncated",
           "final_observations", "final_features", "final_state_grid", "final_state_features"]


def python_stream(config, num_envs, seed, actions):
    """The byte stream rollout_stream.cpp writes, from the Python binding."""
    env = fmeanet.VecEnv(config, num_envs, seed)
    out = bytearray()
    for a in actions:
        env.step(a)
        for name in BUFFERS:
            out += getattr(env, name).tobytes()
        for e in env.events():
            out += struct.pack("<6id", e.episode, e.t, e.agent, e.cause, e.mode, e.effect,
                               e.confidence)
        for f in env.finished_episodes():
            out += struct.pack("<qiddd", f.episode, f.length, f.safe_coverage, f.j_risk,
                               f.episode_return)
    return bytes(out)


def test_same_seed_same_rollout_hash_as_cpp(tmp_path, rollout_stream):
    num_envs, steps = 4, 300
    config_path = tmp_path / "config.json"
    config_path.write_text(json.dumps(SMALL))
    actions = np.random.default_rng(1).integers(0, 5, (steps, num_envs, 3), dtype=np.int32)
    (tmp_path / "actions.bin").write_bytes(actions.tobytes())
    for seed in (5, 6):
        run([rollout_stream, str(config_path), str(num_envs), str(seed),
             str(tmp_path / "actions.bin"), str(tmp_path / f"cpp{seed}.bin")])
    cpp = (tmp_path / "cpp5.bin").read_bytes()
    ours = python_stream(SMALL, num_envs, 5, actions)
    assert len(ours) == len(cpp)
    assert hashlib.sha256(ours).hexdigest() == hashlib.sha256(cpp).hexdigest()
    # The rollout is not trivial: episodes end and events happen.
    env = fmeanet.VecEnv(SMALL, num_envs, 5)
    ended = events = 0
    for a in actions:
        env.step(a)
        ended += len(env.finished_episodes())
        events += len(env.events())
    assert ended >= num_envs and events > 50
    # Another seed, another rollout; int64 actions give the same rollout as int32.
    assert hashlib.sha256((tmp_path / "cpp6.bin").read_bytes()).digest() != \
        hashlib.sha256(cpp).digest()
    assert python_stream(SMALL, num_envs, 5, actions.astype(np.int64)) == ours


def test_buffers_are_zero_copy_views():
    env = fmeanet.VecEnv(SMALL, 4, 3)
    addresses = env.buffer_addresses()
    arrays = {name: getattr(env, name) for name in BUFFERS}
    for name, a in arrays.items():
        assert a.ctypes.data == addresses[name], name
        assert not a.flags.writeable and not a.flags.owndata, name
        assert getattr(env, name) is a, name  # the same object on every access
    layout = env.layout
    assert arrays["observations"].shape == (4, 3, layout["channels"], layout["view"],
                                            layout["view"])
    assert arrays["state_grid"].shape == (4, layout["state_channels"], 10, 10)
    assert arrays["next_cell_classes"].dtype == np.int64
    before = arrays["observations"].copy()
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.integers(0, 5, (4, 3)))
    # The views see the step without being fetched again.
    assert not np.array_equal(before, arrays["observations"])
    assert env.buffer_addresses() == addresses
    state = env.save_state()
    env.reset(9)
    env.load_state(state)
    assert env.buffer_addresses() == addresses
    with pytest.raises(ValueError):
        arrays["rewards"][0, 0] = 1.0
    # The arrays keep the C++ buffers alive after the VecEnv is gone.
    obs = env.observations
    del env, arrays
    assert obs.sum() >= 0


def test_options_turn_buffers_off():
    env = fmeanet.VecEnv(SMALL, 2, 1, observations=False, state=False)
    assert env.observations is None and env.state_grid is None
    assert env.final_observations is None
    assert env.rewards.shape == (2, 3)


def test_save_and_load_state_continue_identically():
    rng = np.random.default_rng(4)
    actions = rng.integers(0, 5, (80, 2, 3))
    a = fmeanet.VecEnv(SMALL, 2, 21)
    for x in actions[:40]:
        a.step(x)
    state = a.save_state()
    b = fmeanet.VecEnv(SMALL, 2, 999)
    b.load_state(state)
    for x in actions[40:]:
        a.step(x)
        b.step(x)
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.costs, b.costs)
    with pytest.raises(ValueError, match="magic"):
        b.load_state(b"not a state at all, not at all")


def test_episode_statistics_and_events():
    config = dict(SMALL, t_max=30)
    env = fmeanet.VecEnv(config, 3, 2)
    rng = np.random.default_rng(5)
    finished, events = [], 0
    for _ in range(120):
        env.step(rng.integers(0, 5, (3, 3)))
        finished += env.finished_episodes()
        for e, f in zip(env.events(), env.failures()):
            assert e.cause == f.cause and e.agent == f.agent
            events += 1
    assert len(finished) >= 9
    assert [s.episode for s in finished] == sorted(s.episode for s in finished)
    for s in finished:
        assert 1 <= s.length <= 30 and 0.0 <= s.safe_coverage <= 1.0
        assert s.failures == sum(s.effect_counts)
    assert events > 0
    assert env.total_env_steps == 360
    assert "a" in env.render_ascii(0)


def test_step_errors_are_value_errors_with_the_cpp_message():
    env = fmeanet.VecEnv(SMALL, 2, 1)
    with pytest.raises(ValueError, match=r"VecEnv::step: 5 actions, expected num_envs x "
                                         r"num_agents = 6"):
        env.step(np.zeros(5, dtype=np.int32))
    with pytest.raises(ValueError, match="action of env 1, agent 2 = 7, expected 0..4"):
        env.step(np.array([[0, 0, 0], [0, 0, 7]]))
    with pytest.raises(ValueError, match="expected an integer array"):
        env.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="element 0 = 4294967297"):
        env.step(np.full((2, 3), 2**32 + 1, dtype=np.int64))
    with pytest.raises(ValueError, match="num_agents"):
        fmeanet.EnvConfig(num_agents=0)
    with pytest.raises(ValueError, match="widht"):
        fmeanet.VecEnv({"widht": 10}, 1, 0)
    with pytest.raises(ValueError):
        fmeanet.VecEnv(SMALL, 0, 0)


def test_config_round_trip(tmp_path):
    c = fmeanet.EnvConfig(**SMALL)
    assert (c.width, c.num_agents, c.t_max) == (10, 3, 60)
    path = tmp_path / "env.json"
    path.write_text(c.to_json())
    assert fmeanet.EnvConfig.load(str(path)).to_json() == c.to_json()
    assert fmeanet.VecEnv(str(path), 1, 0).num_agents == 3
    numpy_values = fmeanet.EnvConfig(width=np.int64(10), height=10, density=np.float32(0.25),
                                     num_agents=3, r_obs=2, t_max=60)
    assert (numpy_values.width, numpy_values.t_max) == (10, 60)
    np.testing.assert_array_equal(c.truth.w_cm, fmeanet.Graph.preset("paper-true").tables().w_cm)


def test_world_replays_a_vec_env_episode():
    env = fmeanet.VecEnv(SMALL, 1, 8)
    world = fmeanet.World(SMALL)
    first = world.reset(env.episode_seed(0), 0)
    np.testing.assert_array_equal(first["observations"].ravel(), env.observations.ravel())
    rng = np.random.default_rng(6)
    while True:
        a = rng.integers(0, 5, 3)
        env.step(a)
        out = world.step(a)
        np.testing.assert_array_equal(out["rewards"], env.rewards[0])
        np.testing.assert_array_equal(out["costs"], env.costs[0])
        if out["terminated"] or out["truncated"]:
            assert env.done[0] == 1.0
            np.testing.assert_array_equal(out["observations"].ravel(),
                                          env.final_observations.ravel())
            break
        np.testing.assert_array_equal(out["observations"].ravel(), env.observations.ravel())
    with pytest.raises(RuntimeError):
        world.step(np.zeros(3, dtype=np.int32))
    with pytest.raises(RuntimeError):
        fmeanet.World(SMALL).step(np.zeros(3, dtype=np.int32))
