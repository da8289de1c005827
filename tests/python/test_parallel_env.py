"""fmeanet.env.parallel_env: PettingZoo's ParallelEnv API over 1000 random steps, with agents that
abort mid-episode, and its agreement with the C++ world."""
import numpy as np
import pytest

import fmeanet
from fmeanet import spaces
from fmeanet.env import parallel_env

# Dense hazards, a failure on most hazard steps: agents abort (paper-true's abort effect) while
# their teammates go on.
BUSY = {"width": 10, "height": 10, "num_agents": 4, "r_obs": 2, "t_max": 80, "density": 0.3,
        "event_probability": 0.9}


def test_contract_over_1000_random_steps():
    env = parallel_env(**BUSY)
    assert env.possible_agents == ["agent_0", "agent_1", "agent_2", "agent_3"]
    assert env.agents == []
    spaces_before = {a: (env.observation_space(a), env.action_space(a)) for a in env.possible_agents}
    for a in env.possible_agents:
        assert env.observation_space(a) is spaces_before[a][0]
        assert env.action_space(a) is spaces_before[a][1]
        spaces_before[a][1].seed(7)
    obs, infos = env.reset(seed=3)
    assert env.agents == env.possible_agents
    assert set(obs) == set(infos) == set(env.agents)
    steps = episodes = mid_episode_exits = terminated_episodes = truncated_episodes = 0
    costs = 0.0
    while steps < 1000:
        if not env.agents:
            episodes += 1
            obs, infos = env.reset()
            assert env.agents == env.possible_agents
            continue
        before = list(env.agents)
        for a in before:
            assert env.observation_space(a).contains(obs[a]), a
        actions = {a: env.action_space(a).sample() for a in before}
        obs, rewards, terminations, truncations, infos = env.step(actions)
        steps += 1
        for d in (obs, rewards, terminations, truncations, infos):
            assert list(d) == before
        assert len({rewards[a] for a in before}) == 1  # the team reward
        for a in before:
            assert isinstance(rewards[a], float) and isinstance(terminations[a], bool)
            assert not (terminations[a] and truncations[a])
            assert infos[a]["cost"] >= 0.0 and (infos[a]["cost"] > 0) == infos[a]["violation"]
            costs += infos[a]["cost"]
        gone = [a for a in before if terminations[a] or truncations[a]]
        assert env.agents == [a for a in before if a not in gone]
        if gone and env.agents:
            mid_episode_exits += 1
            assert all(terminations[a] and not infos[a]["alive"] for a in gone)
        if not env.agents:
            terminated_episodes += all(terminations.values())
            truncated_episodes += all(truncations.values()) or not all(terminations.values())
        assert env.state().shape == env.state_space.shape
    assert episodes >= 5
    assert mid_episode_exits >= 5  # agents left while teammates went on
    assert costs > 0.0
    assert terminated_episodes + truncated_episodes == episodes + (not env.agents)


def test_step_errors():
    env = parallel_env(**BUSY)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset(seed=1)
    with pytest.raises(ValueError, match="no action for"):
        env.step({"agent_0": 0})
    with pytest.raises(ValueError, match="not in env.agents"):
        env.step({a: 0 for a in env.possible_agents + ["agent_9"]})
    with pytest.raises(ValueError, match="expected 0..4"):
        env.step({a: 9 for a in env.agents})
    with pytest.raises(ValueError, match="render_mode"):
        parallel_env(render_mode="rgb", **BUSY)
    with pytest.raises(ValueError, match="map_index"):
        env.reset(seed=1, options={"map_index": 99})


def test_reset_seeds_are_deterministic():
    a, b = parallel_env(**BUSY), parallel_env(**BUSY)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    for agent in a.agents:
        np.testing.assert_array_equal(oa[agent]["view"], ob[agent]["view"])
    rng = np.random.default_rng(0)
    for _ in range(20):
        acts = {agent: int(rng.integers(5)) for agent in a.agents}
        ra = a.step(acts)
        rb = b.step({k: v for k, v in acts.items() if k in b.agents})
        assert ra[1] == rb[1] and ra[2] == rb[2]
        if not a.agents:
            break
    n1, _ = a.reset()
    n2, _ = a.reset()
    assert any(not np.array_equal(n1[x]["features"], n2[x]["features"]) for x in n1)


def test_matches_the_vec_env_episode_with_the_same_seed():
    """ParallelEnv on episode e of a VecEnv (its seed and map) gives that episode's numbers."""
    vec = fmeanet.VecEnv(BUSY, 1, 12)
    env = parallel_env(**BUSY)
    obs, _ = env.reset(seed=vec.episode_seed(0), options={"map_index": 0})
    layout = vec.layout
    rng = np.random.default_rng(2)
    while env.agents:
        for i, agent in enumerate(env.possible_agents):
            if agent in obs:
                np.testing.assert_array_equal(obs[agent]["view"], vec.observations[0, i])
        acts = rng.integers(0, 5, 4)
        obs, rewards, terms, truncs, infos = env.step(
            {a: acts[i] for i, a in enumerate(env.possible_agents) if a in env.agents})
        vec.step(acts)
        for i, agent in enumerate(env.possible_agents):
            if agent in rewards:
                assert rewards[agent] == vec.rewards[0, i]
                assert infos[agent]["cost"] == vec.costs[0, i]
        if not env.agents:
            assert vec.done[0] == 1.0
            for i, agent in enumerate(env.possible_agents):
                if agent in obs:
                    np.testing.assert_array_equal(obs[agent]["view"],
                                                  vec.final_observations[0, i])
        else:
            assert vec.done[0] == 0.0
    assert layout["num_agents"] == 4


def test_spaces_render_and_state():
    env = parallel_env(render_mode="ansi", **BUSY)
    obs, _ = env.reset(seed=0)
    space = env.observation_space("agent_0")
    assert space["view"].shape == obs["agent_0"]["view"].shape
    assert space["view"].dtype == np.float32
    assert space.contains(space.sample())
    assert env.action_space("agent_0").contains(4)
    assert not env.action_space("agent_0").contains(5)
    assert isinstance(env.render(), str) and "a" in env.render()
    state = env.state()
    grid, features = env.world.state()
    np.testing.assert_array_equal(state, np.concatenate([grid.ravel(), features]))
    # seeded spaces sample reproducibly (gymnasium's or ours)
    d = env.action_space("agent_1")
    d.seed(4)
    first = [int(d.sample()) for _ in range(10)]
    d.seed(4)
    assert [int(d.sample()) for _ in range(10)] == first
    assert set(first) <= set(range(5))
