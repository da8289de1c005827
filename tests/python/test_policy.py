"""fmeanet.policy: checkpoints of `fmeanet train` loaded and acted with from Python, the GRU
actor's state, the TorchScript export (and, where PyTorch is importable, torch.jit.load of it
giving the same logits), and that `import fmeanet` alone never loads LibTorch."""
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import SOURCE_DIR, run

TINY = ["--set", "width=10", "--set", "height=10", "--set", "num_agents=3", "--set", "r_obs=2",
        "--set", "t_max=60", "--set", "num_envs=4", "--set", "rollout_steps=16",
        "--set", "threads=1"]


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory, fmeanet_cli):
    """A feedforward and a GRU checkpoint of a few iterations."""
    root = tmp_path_factory.mktemp("policies")
    out = {}
    for name, extra in [("mlp", []), ("gru", ["--set", "actor_gru=true", "--set", "gru_chunk=8"])]:
        run([fmeanet_cli, "train", "--steps", "1500", "--out", str(root / name)] + TINY + extra)
        out[name] = root / name / "checkpoint"
    return out


def test_load_describes_the_policy_and_its_world(checkpoints):
    import fmeanet.policy
    p = fmeanet.policy.load(checkpoints["mlp"])
    assert p.config["method"] == "fmea-net" and p.agent_steps >= 1500
    assert p.shape["actor_gru"] is False and p.shape["num_actions"] == 5
    assert (p.env_config.width, p.env_config.height, p.env_config.num_agents) == (10, 10, 3)
    layout = p.env_config.layout
    assert p.shape["view_channels"] == layout["channels"]
    assert p.shape["view_size"] == layout["view"]
    assert p.shape["agent_features"] == layout["features"]
    with pytest.raises(ValueError, match="not a checkpoint"):
        fmeanet.policy.load(checkpoints["mlp"].parent / "nothing-here")


def test_act_on_every_env_shape(checkpoints):
    import fmeanet.policy
    from fmeanet.env import parallel_env, vector_env
    p = fmeanet.policy.load(checkpoints["mlp"], seed=3)
    vec = vector_env(4, config=p.env_config)
    obs, _ = vec.reset(seed=0)
    actions = p.act(obs)
    assert actions.shape == (4, 3) and actions.dtype.kind == "i"
    assert ((0 <= actions) & (actions < 5)).all()
    vec.step(actions)  # what act returns is what step takes
    # Deterministic actions are the argmax of the logits of forward().
    view = obs["view"].reshape((-1,) + obs["view"].shape[2:])
    features = obs["features"].reshape(12, -1)
    out = p.forward(view, features)
    assert out["logits"].shape == (12, 5) and out["risk"].shape[0] == 12
    np.testing.assert_allclose(out["cause_probs"].sum(-1), 1.0, rtol=1e-5)
    np.testing.assert_array_equal(p.act(obs, deterministic=True).ravel(),
                                  np.argmax(out["logits"], 1))
    np.testing.assert_array_equal(p.act(view, features, deterministic=True),
                                  np.argmax(out["logits"], 1))
    # parallel_env's per-agent dicts.
    env = parallel_env(config=p.env_config)
    o, _ = env.reset(seed=1)
    chosen = p.act(o)
    assert set(chosen) == set(env.agents) and all(isinstance(a, int) for a in chosen.values())
    env.step(chosen)


def test_sampling_follows_the_policy_and_its_seed(checkpoints):
    import fmeanet.policy
    p = fmeanet.policy.load(checkpoints["mlp"], seed=5)
    rng = np.random.default_rng(0)
    layout = p.env_config.layout
    view = (rng.random((1, layout["channels"], layout["view"], layout["view"])) < 0.3)
    features = rng.random((1, layout["features"])).astype(np.float32)
    logits = p.forward(view, features)["logits"][0]
    probs = np.exp(logits - logits.max())
    probs /= probs.sum()
    draws = 20000
    many_view = np.repeat(view, draws, 0)
    many_features = np.repeat(features, draws, 0)
    counts = np.bincount(p.act(many_view, many_features), minlength=5)
    # Each frequency within 5 standard errors of its probability.
    assert np.all(np.abs(counts / draws - probs) <= 5 * np.sqrt(probs * (1 - probs) / draws) + 1e-9)
    p.reseed(9)
    first = p.act(many_view[:200], many_features[:200])
    p.reseed(9)
    np.testing.assert_array_equal(p.act(many_view[:200], many_features[:200]), first)


def test_gru_state_is_carried_and_reset(checkpoints):
    import fmeanet.policy
    p = fmeanet.policy.load(checkpoints["gru"])
    assert p.shape["actor_gru"] is True
    layout = p.env_config.layout
    rng = np.random.default_rng(1)
    view = (rng.random((3, layout["channels"], layout["view"], layout["view"])) < 0.3)
    features = rng.random((3, layout["features"])).astype(np.float32)
    h = p.shape["hidden"]
    first = p.forward(view, features)  # hidden None: zeros
    np.testing.assert_array_equal(first["logits"],
                                  p.forward(view, features, np.zeros((3, h)))["logits"])
    second = p.forward(view, features, first["hidden"])
    assert not np.allclose(first["hidden"], second["hidden"])
    # act() carries the state: its second call acts on forward(..., first hidden).
    p.act(view, features, deterministic=True)
    np.testing.assert_array_equal(p.act(view, features, deterministic=True),
                                  np.argmax(second["logits"], 1))
    p.reset()  # a new episode: zeros again
    np.testing.assert_array_equal(p.act(view, features, deterministic=True),
                                  np.argmax(first["logits"], 1))
    p.act(view, features)
    # starts=True rows begin again from zeros, the others go on.
    chosen = p.act(view, features, deterministic=True, starts=[True, False, True])
    assert chosen[0] == np.argmax(first["logits"][0]) and chosen[2] == np.argmax(
        first["logits"][2])
    with pytest.raises(ValueError, match="hidden has 2 rows, expected 3"):
        p.forward(view, features, np.zeros((2, h)))


def test_errors_name_the_argument_and_the_expected_shape(checkpoints):
    import fmeanet.policy
    p = fmeanet.policy.load(checkpoints["mlp"])
    c, v, f = p.shape["view_channels"], p.shape["view_size"], p.shape["agent_features"]
    with pytest.raises(ValueError, match=rf"view: expected shape \(rows, {c}, {v}, {v}\) "
                                         r"\(this policy's\), got \(2, 3\)"):
        p.forward(np.zeros((2, 3)), np.zeros((2, f)))
    with pytest.raises(ValueError, match="view has 2 rows, features 3"):
        p.forward(np.zeros((2, c, v, v)), np.zeros((3, f)))
    with pytest.raises(ValueError, match="features: expected a NumPy array, got list"):
        p.forward(np.zeros((2, c, v, v)), [[0.0] * f] * 2)
    with pytest.raises(ValueError, match="hidden: this policy's actor is feedforward"):
        p.forward(np.zeros((2, c, v, v)), np.zeros((2, f)), np.zeros((2, 8)))
    with pytest.raises(ValueError, match="features missing"):
        p.act(np.zeros((2, c, v, v)))


@pytest.mark.parametrize("kind", ["mlp", "gru"])
def test_torchscript_export_gives_the_same_logits(checkpoints, tmp_path, fmeanet_cli, kind):
    import fmeanet.policy
    p = fmeanet.policy.load(checkpoints[kind])
    cli_file, api_file = tmp_path / "cli.pt", tmp_path / "api.pt"
    out, _ = run([fmeanet_cli, "export-torchscript", "--checkpoint", str(checkpoints[kind]),
                  "--out", str(cli_file)])
    assert f"wrote {cli_file}" in out
    p.export_torchscript(api_file)
    assert cli_file.stat().st_size > 10_000 and api_file.stat().st_size > 10_000
    torch = pytest.importorskip("torch", reason="python3-torch is not installed (the export is "
                                "checked against the C++ actor in tests/policy/export_test.cpp)")
    layout = p.env_config.layout
    rng = np.random.default_rng(2)
    view = (rng.random((6, layout["channels"], layout["view"], layout["view"])) < 0.3) \
        .astype(np.float32)
    features = (rng.random((6, layout["features"])) * 2 - 1).astype(np.float32)
    expected = p.forward(view, features)
    for path in (cli_file, api_file):
        module = torch.jit.load(str(path))
        inputs = [torch.from_numpy(view), torch.from_numpy(features)]
        if kind == "gru":
            inputs.append(torch.zeros(6, p.shape["hidden"]))
        result = module(*inputs)
        np.testing.assert_allclose(result[0].numpy(), expected["logits"], rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(result[2].numpy(), expected["risk"], rtol=1e-4, atol=1e-6)
        if kind == "gru":
            np.testing.assert_allclose(result[3].numpy(), expected["hidden"], rtol=1e-4,
                                       atol=1e-6)


def test_import_fmeanet_alone_does_not_load_libtorch():
    code = ("import fmeanet, fmeanet.env\n"
            "maps = open('/proc/self/maps').read()\n"
            "print('torch' in maps)\n"
            "import fmeanet.policy\n"
            "maps = open('/proc/self/maps').read()\n"
            "print('libtorch' in maps)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=dict(os.environ), cwd=str(SOURCE_DIR))
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["False", "True"]
