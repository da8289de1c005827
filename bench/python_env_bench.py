#!/usr/bin/env python3
"""VecEnv.step and vector_env's step from Python against the C++ loop of bench/env_bench.

The setting of env_bench's VecEnvStep/full: 20x20, N = 5, B = 64, medium density, default
options (observations [B*N, 9, 9, 9], features, next-cell labels, centralized state), random
actions drawn every step (here by NumPy, one (64, 5) int32 array per step, inside the timed
loop as env_bench draws its own). Rates are agent-steps/s; the two are measured alternately,
`--repetitions` times each, so that both see the same load on a shared machine, and the report
gives the medians and their ratios (targets: VecEnv.step >= 80% of C++, fmeanet.env.vector_env's
step, with its per-agent flags and infos, >= 90%), per wall second and per CPU
second of the process: on a loaded machine the wall rate also measures the other processes, and
env_bench's own agent_steps/s counter is the CPU-time rate.

  PYTHONPATH=build/python python3 bench/python_env_bench.py [--build build] [--repetitions 5]
       [--json out.json]
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

import numpy as np

import fmeanet

NUM_ENVS = 64


def python_rate(steps, no_abort, api="VecEnv"):
    """(agent-steps per wall second, per CPU second of this process) over `steps` steps of a
    fresh VecEnv (api "VecEnv") or vector_env (api "vector_env"), as env_bench measures a fresh
    VecEnv over its iterations: the cost of a step changes as agents abort, so both must cover
    the same stretch of their episodes."""
    config = {"effects": {"abort_removes_agent": False}} if no_abort else {}
    rng = np.random.default_rng(1)
    warm = fmeanet.VecEnv(config, NUM_ENVS, 2)
    for _ in range(20):
        warm.step(rng.integers(0, 5, (NUM_ENVS, 5), dtype=np.int32))
    if api == "vector_env":
        env = fmeanet.env.vector_env(NUM_ENVS, **config)
        env.reset(seed=1)
    else:
        env = fmeanet.VecEnv(config, NUM_ENVS, 1)
    n = env.num_agents
    wall0, cpu0 = time.perf_counter(), time.process_time()
    done = 0
    while done < steps:
        # New random actions for every step, drawn in blocks of 100 steps inside the timed loop
        # (one NumPy call per step would cost 10-15 us, as much as 15% of a step).
        block = rng.integers(0, 5, (min(100, steps - done), NUM_ENVS, n), dtype=np.int32)
        for actions in block:
            env.step(actions)
        done += len(block)
    wall, cpu = time.perf_counter(), time.process_time()
    agent_steps = steps * NUM_ENVS * n
    return agent_steps / (wall - wall0), agent_steps / (cpu - cpu0)


def cpp_rate(env_bench, no_abort):
    """(agent-steps per wall second, per CPU second) of env_bench, which times each benchmark
    for at least 1 s (its MinTime); its agent_steps/s counter is the CPU-time rate."""
    name = "VecEnvStep/full_no_abort" if no_abort else "VecEnvStep/full"
    out = json.loads(subprocess.run(
        [env_bench, f"--benchmark_filter=^{name}/min_time", "--benchmark_format=json"],
        capture_output=True, text=True, check=True).stdout)
    run = out["benchmarks"][0]
    assert run["time_unit"] == "ns"
    per_step = NUM_ENVS * 5
    return (per_step / (run["real_time"] * 1e-9), run["agent_steps/s"], int(run["iterations"]),
            out["context"])


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--build", default="build", help="build folder holding bench/env_bench")
    p.add_argument("--repetitions", type=int, default=5)
    p.add_argument("--no-abort", action="store_true",
                   help="abort_removes_agent = false (env_bench's full_no_abort)")
    p.add_argument("--json", help="also write the numbers to this file")
    a = p.parse_args()
    env_bench = os.path.join(a.build, "bench", "env_bench")
    if not os.path.isfile(env_bench):
        sys.exit(f"python_env_bench: {env_bench} not found (cmake --build {a.build} "
                 "--target env_bench)")
    cpp_wall, cpp_cpu, py_wall, py_cpu, vec_wall, vec_cpu = [], [], [], [], [], []
    context = {}
    for r in range(a.repetitions):
        wall, cpu, iterations, context = cpp_rate(env_bench, a.no_abort)
        cpp_wall.append(wall)
        cpp_cpu.append(cpu)
        wall, cpu = python_rate(iterations, a.no_abort)
        py_wall.append(wall)
        py_cpu.append(cpu)
        wall, cpu = python_rate(iterations, a.no_abort, api="vector_env")
        vec_wall.append(wall)
        vec_cpu.append(cpu)
        print(f"repetition {r + 1}: C++ {cpp_wall[-1]:,.0f} wall / {cpp_cpu[-1]:,.0f} CPU, "
              f"VecEnv {py_wall[-1]:,.0f} / {py_cpu[-1]:,.0f}, vector_env {vec_wall[-1]:,.0f} / "
              f"{vec_cpu[-1]:,.0f} agent-steps/s", flush=True)
    med = statistics.median
    result = {
        "setting": "20x20, N=5, B=64, medium density, observations and state"
                   + (", no aborts" if a.no_abort else ""),
        "cpu": cpu_name(), "num_cpus": context.get("num_cpus"),
        "cpp_wall": cpp_wall, "cpp_cpu": cpp_cpu, "python_wall": py_wall, "python_cpu": py_cpu,
        "ratio_wall": med(py_wall) / med(cpp_wall), "ratio_cpu": med(py_cpu) / med(cpp_cpu),
        "vector_env_wall": vec_wall, "vector_env_cpu": vec_cpu,
        "vector_env_ratio_wall": med(vec_wall) / med(cpp_wall),
        "vector_env_ratio_cpu": med(vec_cpu) / med(cpp_cpu),
    }
    print(f"{result['setting']} on {result['cpu']}")
    print(f"medians, agent-steps per wall second: C++ {med(cpp_wall):,.0f}, Python "
          f"{med(py_wall):,.0f} ({100 * result['ratio_wall']:.1f}%)")
    print(f"medians, agent-steps per CPU second:  C++ {med(cpp_cpu):,.0f}, Python "
          f"{med(py_cpu):,.0f} ({100 * result['ratio_cpu']:.1f}%)  (target >= 80%)")
    print(f"vector_env, per wall second: {med(vec_wall):,.0f} "
          f"({100 * result['vector_env_ratio_wall']:.1f}%); per CPU second: {med(vec_cpu):,.0f} "
          f"({100 * result['vector_env_ratio_cpu']:.1f}%)  (target >= 90%)")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    main()
