"""Shared fixtures of the Python tests: where the CLI and the C++ rollout program are.

ctest sets FMEANET, ROLLOUT_STREAM and PYTHONPATH (tests/python/CMakeLists.txt); run by hand:
  PYTHONPATH=build/python FMEANET=build/cli/fmeanet \
  ROLLOUT_STREAM=build/tests/python/rollout_stream python3 -m pytest tests/python
"""
import os
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]


def _program(variable, default):
    path = pathlib.Path(os.environ.get(variable, SOURCE_DIR / default))
    if not path.is_file():
        pytest.fail(f"{variable}: {path} not found (build it, or set {variable})")
    return str(path)


@pytest.fixture(scope="session")
def fmeanet_cli():
    return _program("FMEANET", "build/cli/fmeanet")


@pytest.fixture(scope="session")
def rollout_stream():
    return _program("ROLLOUT_STREAM", "build/tests/python/rollout_stream")


def run(args, expect_rc=0):
    """Runs a command; returns (stdout, stderr); fails the test on another exit code."""
    p = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert p.returncode == expect_rc, f"{args}: rc {p.returncode}\n{p.stdout}\n{p.stderr}"
    return p.stdout, p.stderr
