"""The examples in examples/python run, and `cmake --install` gives an importable package."""
import os
import pathlib
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR, run

EXAMPLES = SOURCE_DIR / "examples" / "python"


@pytest.mark.parametrize("script,args,expect", [
    ("random_parallel_rollout.py", ["--episodes", "2"], "episode 1:"),
    ("calibrate_and_plot.py", ["--n", "2000"], "max |calibrated - truth|"),
    ("ppo_vec_env.py", ["--iterations", "2", "--num-envs", "4", "--steps", "16"],
     None),  # "iteration 2:" with PyTorch, the skip message without
    ("ippo_vector_env.py", ["--agent-steps", "1000", "--num-envs", "4", "--steps", "32"], None),
])
def test_example_runs(tmp_path, script, args, expect):
    if script in ("calibrate_and_plot.py", "ippo_vector_env.py"):
        args = args + ["--out", str(tmp_path / ("tables.png" if "calibrate" in script else "ippo"))]
    out, _ = run([sys.executable, str(EXAMPLES / script)] + args)
    if expect is None:
        try:
            import torch  # noqa: F401
            expect = ("iteration 2: charts/episodic_return" if script == "ppo_vec_env.py"
                      else "iteration 3/3: 1,152 agent-steps")
        except ImportError:
            expect = "skipped, PyTorch is not installed"
    assert expect in out
    if script == "ippo_vector_env.py" and "wrote" in out:
        rows = (tmp_path / "ippo" / "ippo.csv").read_text().splitlines()
        assert len(rows) == 4 and rows[0].startswith("iteration,agent_steps")
    if script == "calibrate_and_plot.py" and "wrote" in out:
        assert (tmp_path / "tables.png").stat().st_size > 10_000


def test_watch_policy_trains_loads_and_records_a_gif(tmp_path, fmeanet_cli):
    out, _ = run([sys.executable, str(EXAMPLES / "watch_policy.py"), "--steps", "1500",
                  "--fmeanet", fmeanet_cli, "--out", str(tmp_path)])
    assert "frames; safe coverage" in out
    try:
        from PIL import Image
    except ImportError:
        assert "GIF skipped: python3-pil is not installed" in out
        return
    gif = tmp_path / "episode.gif"
    assert f"wrote {tmp_path}/episode.gif" in out
    frames = int(out.split(" frames")[0].split()[-1])
    with Image.open(gif) as image:
        # One frame per step and the start; Pillow merges consecutive identical frames.
        assert 2 <= image.n_frames <= frames


def test_cmake_install_gives_an_importable_package(tmp_path):
    build = os.environ.get("FMEA_BINARY_DIR", str(SOURCE_DIR / "build"))
    run(["cmake", "--install", build, "--prefix", str(tmp_path)])
    packages = list(tmp_path.glob("lib/python3*/dist-packages/fmeanet"))
    assert len(packages) == 1, list(tmp_path.rglob("fmeanet*"))
    names = {p.name for p in packages[0].iterdir()}
    assert {"__init__.py", "_checks.py", "env.py", "policy.py", "spaces.py", "vector.py"} <= names
    assert any(n.startswith("_fmeanet.") and n.endswith(".so") for n in names)
    assert any(n.startswith("_policy.") and n.endswith(".so") for n in names)
    env = dict(os.environ, PYTHONPATH=str(packages[0].parent))
    code = ("import fmeanet, numpy as np; t = fmeanet.Graph.preset('paper-true').tables(); "
            "print(fmeanet.__file__); print(float(fmeanet.forward(t, np.full(6, 1/6)).risk[0]))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       cwd=str(tmp_path))
    assert p.returncode == 0, p.stderr
    location, risk = p.stdout.split()
    assert pathlib.Path(location).is_relative_to(tmp_path)
    assert float(risk) > 0.0
