"""fmeanet.env.vector_env: the batched multi-agent API over VecEnv, checked step by step against
ParallelEnv replays of the same episodes (auto-reset, padding, per-agent flags, final
observations), and its zero-copy views."""
import warnings

import numpy as np
import pytest

import fmeanet
from fmeanet.env import parallel_env, vector_env

# Short episodes, agents aborting often, so that truncations, terminations and aborts in the
# step that truncates an episode all happen within a few hundred steps.
BUSY = {"width": 10, "height": 10, "num_agents": 4, "r_obs": 2, "t_max": 20, "density": 0.35,
        "event_probability": 0.9}


def test_shapes_spaces_and_metadata():
    env = vector_env(3, **BUSY)
    obs, infos = env.reset(seed=0)
    layout = env.vec_env.layout
    c, v, f = layout["channels"], layout["view"], layout["features"]
    assert obs["view"].shape == (3, 4, c, v, v) and obs["view"].dtype == np.float32
    assert obs["features"].shape == (3, 4, f) and obs["features"].dtype == np.float32
    assert env.observation_space["view"].shape == (3, 4, c, v, v)
    assert env.single_observation_space["view"].shape == (c, v, v)
    assert env.observation_space.contains({k: a.copy() for k, a in obs.items()})
    assert env.action_space.shape == (3, 4) and env.action_space.contains(np.zeros((3, 4), int))
    assert not env.action_space.contains(np.full((3, 4), 5))
    assert env.single_action_space.n == 5
    assert env.num_envs == 3 and env.num_agents == 4
    assert env.possible_agents == [f"agent_{i}" for i in range(4)]
    mode = env.metadata["autoreset_mode"]
    assert getattr(mode, "value", mode) == "SameStep"  # Gymnasium's AutoresetMode.SAME_STEP
    assert infos["alive"].dtype == bool and infos["alive"].all()
    assert not infos["acting"].any()  # nobody acted yet
    for key in ("cost", "violation", "alive", "acting"):
        assert infos["_" + key].shape == (3,) and infos["_" + key].all()
    o, r, te, tr, i = env.step(np.zeros((3, 4), dtype=np.int64))
    assert r.shape == te.shape == tr.shape == i["cost"].shape == (3, 4)
    assert te.dtype == tr.dtype == bool and r.dtype == np.float32
    assert state_shape(env) == (3, layout["state_channels"] * layout["height"] * layout["width"]
                                + layout["state_features"])


def state_shape(env):
    return env.state().shape


def test_every_step_agrees_with_parallel_env_replays_of_its_episodes():
    """World b's episodes, replayed one by one by a ParallelEnv from their seeds (episode ids in
    the documented order: 0..B-1 at reset, then one per end in env order), give the same
    observations, rewards, costs, per-agent terminations and truncations, alive masks, final
    observations and episode statistics at every step."""
    num_envs = 6
    env = vector_env(num_envs, **BUSY)
    vec = env.vec_env
    obs, infos = env.reset(seed=9)
    num_maps = parallel_env(**BUSY).world.num_maps
    replays, episode_ids, next_id = [], list(range(num_envs)), num_envs
    replay_obs = []
    for b in range(num_envs):
        p = parallel_env(**BUSY)
        o, _ = p.reset(seed=vec.episode_seed(b), options={"map_index": b % num_maps})
        replays.append(p)
        replay_obs.append(o)
    rng = np.random.default_rng(4)
    counts = {"terminated": 0, "truncated": 0, "abort_mid": 0, "abort_at_truncation": 0,
              "padded": 0}
    for _ in range(400):
        for b, p in enumerate(replays):  # observations before the step
            for i, agent in enumerate(p.possible_agents):
                if agent in p.agents:
                    np.testing.assert_array_equal(obs["view"][b, i], replay_obs[b][agent]["view"])
                    np.testing.assert_array_equal(obs["features"][b, i],
                                                  replay_obs[b][agent]["features"])
                assert infos["alive"][b, i] == (agent in p.agents)
        actions = rng.integers(0, 5, (num_envs, 4))
        obs, rewards, terms, truncs, infos = env.step(actions)
        next_replays = []
        for b, p in enumerate(replays):
            acting = list(p.agents)
            po, pr, pte, ptr, pinfo = p.step({a: actions[b, p._index[a]] for a in acting})
            for i, agent in enumerate(p.possible_agents):
                assert infos["acting"][b, i] == (agent in acting)
                if agent not in acting:
                    counts["padded"] += 1
                    assert not terms[b, i] and not truncs[b, i]
                    continue
                assert rewards[b, i] == pr[agent]
                assert infos["cost"][b, i] == pinfo[agent]["cost"]
                assert terms[b, i] == pte[agent] and truncs[b, i] == ptr[agent]
                if pte[agent] and p.agents:
                    counts["abort_mid"] += 1
                if pte[agent] and not p.agents and any(ptr.values()):
                    counts["abort_at_truncation"] += 1
            if p.agents:
                replay_obs[b] = po
                assert "final_obs" not in infos or not infos["_final_obs"][b]
                continue
            # The episode ended: its last observations and statistics are in infos, the
            # observations already show the next episode.
            counts["terminated" if any(pte.values()) and not any(ptr.values())
                   else "truncated"] += 1
            assert infos["_final_obs"][b] and infos["final_info"]["_episode"][b]
            for i, agent in enumerate(p.possible_agents):
                if agent in po:
                    np.testing.assert_array_equal(infos["final_obs"][b]["view"][i],
                                                  po[agent]["view"])
            stats = infos["final_info"]["episode"][b]
            assert stats.safe_coverage == p.world.stats().safe_coverage
            assert stats.j_risk == p.world.stats().j_risk
            episode_ids[b] = next_id
            next_id += 1
            q = parallel_env(**BUSY)
            replay_obs[b], _ = q.reset(seed=vec.episode_seed(episode_ids[b]),
                                       options={"map_index": episode_ids[b] % num_maps})
            next_replays.append((b, q))
        for b, q in next_replays:
            replays[b] = q
    assert counts["terminated"] >= 3 and counts["truncated"] >= 20
    assert counts["abort_mid"] >= 20 and counts["padded"] >= 100
    assert counts["abort_at_truncation"] >= 1  # the abort that the auto-reset hides


def test_views_are_zero_copy_unless_copy_is_asked():
    env = vector_env(2, **BUSY)
    obs, _ = env.reset(seed=1)
    addresses = env.vec_env.buffer_addresses()
    assert obs["view"].__array_interface__["data"][0] == addresses["observations"]
    assert obs["features"].__array_interface__["data"][0] == addresses["features"]
    o, r, te, tr, infos = env.step(np.zeros((2, 4), dtype=np.int32))
    assert o["view"] is obs["view"]  # the same view, rewritten in place
    assert r.__array_interface__["data"][0] == addresses["rewards"]
    assert infos["cost"].__array_interface__["data"][0] == addresses["costs"]
    assert not o["view"].flags.writeable and not te.flags.writeable
    copying = vector_env(2, copy=True, **BUSY)
    c_obs, _ = copying.reset(seed=1)
    assert not np.shares_memory(c_obs["view"], copying.vec_env.observations)
    c1, *_ = copying.step(np.zeros((2, 4), dtype=np.int32))
    np.testing.assert_array_equal(c1["view"], o["view"])  # same worlds, same step
    kept = c1["view"]
    c2, *_ = copying.step(np.ones((2, 4), dtype=np.int32))
    assert c2["view"] is not kept and not np.shares_memory(c2["view"], copying.vec_env.observations)
    assert not np.array_equal(kept, c2["view"])  # the kept copy was not rewritten


def test_seeds_reset_options_and_the_costs_tuple():
    def rollout(env, seed, steps=60):
        env.reset(seed=seed)
        rng = np.random.default_rng(0)
        out = []
        for _ in range(steps):
            o, r, te, tr, i = env.step(rng.integers(0, 5, (env.num_envs, 4)))
            out.append((o["view"].copy(), r.copy(), te.copy(), tr.copy()))
        return out

    env = vector_env(3, **BUSY)
    a, b, other = rollout(env, 5), rollout(env, 5), rollout(env, 6)
    assert all(np.array_equal(x, y) for s, t in zip(a, b) for x, y in zip(s, t))
    assert not all(np.array_equal(s[0], t[0]) for s, t in zip(a, other))
    assert not np.array_equal(a[0][0][0], a[0][0][1])  # each world plays its own episode
    # reset() without a seed: the first is that of seed 0, later ones start new episodes.
    fresh = vector_env(3, **BUSY)
    assert np.array_equal(fresh.reset()[0]["view"], vector_env(3, **BUSY).reset(seed=0)[0]["view"])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fresh.reset(options={"options": 1})
        fresh.reset(options={"options": 1})
    assert [str(w.message) for w in caught] == [
        "reset options: ignoring 'options', which fmeanet.env does not know (it takes none)"]
    with pytest.raises(ValueError, match=r"options = 3 \(int\), expected a dict such as \{\}"):
        fresh.reset(options=3)
    with pytest.raises(ValueError, match=r"seed = 1.5 \(float\), expected an integer"):
        fresh.reset(seed=1.5)
    six = vector_env(3, costs="tuple", **BUSY)
    six.reset(seed=5)
    env.reset(seed=5)
    seen = 0.0
    for _ in range(30):
        actions = np.full((3, 4), 1)
        o5, r5, te5, tr5, i5 = env.step(actions)
        o6, r6, c6, te6, tr6, i6 = six.step(actions)
        np.testing.assert_array_equal(c6, i5["cost"])
        np.testing.assert_array_equal(r6, r5)
        seen += float(c6.sum())
    assert seen > 0


def test_errors_render_and_close():
    with pytest.raises(ValueError, match=r"num_envs = 0 \(int\), expected an integer >= 1"):
        vector_env(0)
    with pytest.raises(ValueError, match="render_mode = 'human', expected None or one of "
                                         "'rgb_array', 'ansi'"):
        vector_env(2, render_mode="human")
    env = vector_env(2, render_mode="rgb_array", **BUSY)
    with pytest.raises(RuntimeError, match=r"step\(\) before reset\(\)"):
        env.step(np.zeros((2, 4), dtype=np.int32))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="expected an integer array"):
        env.step(np.zeros((2, 4)))
    with pytest.raises(ValueError, match="8"):  # the count the C++ step expects
        env.step(np.zeros((2, 3), dtype=np.int32))
    frames = env.render()
    assert len(frames) == 2 and all(f.dtype == np.uint8 and f.shape[2] == 3 for f in frames)
    np.testing.assert_array_equal(frames[1], env.vec_env.render_rgb(1))
    ansi = vector_env(2, render_mode="ansi", **BUSY)
    ansi.reset(seed=0)
    assert all(isinstance(t, str) for t in ansi.render())
    assert vector_env(1, **BUSY).render() is None
    env.close()
    env.close()  # again: no error
    for call in (lambda: env.reset(), lambda: env.step(np.zeros((2, 4), dtype=np.int32)),
                 env.render, env.state):
        with pytest.raises(RuntimeError, match="after close"):
            call()
    with pytest.raises(RuntimeError, match="state=False"):
        stateless = vector_env(1, state=False, **BUSY)
        stateless.reset(seed=0)
        stateless.state()


def test_vec_env_flags_restart_on_reset_and_load_state():
    vec = fmeanet.VecEnv(BUSY, 2, 3)
    rng = np.random.default_rng(1)
    for _ in range(15):
        vec.step_agents(rng.integers(0, 5, (2, 4), dtype=np.int32))
    saved = vec.save_state()
    assert vec.acting.any()
    vec.reset(4)
    assert not vec.acting.any() and not vec.ended_terminated.any() and vec.alive_mask.all()
    vec.load_state(saved)
    np.testing.assert_array_equal(vec.alive_mask, vec.alive > 0)
    assert not vec.acting.any()
