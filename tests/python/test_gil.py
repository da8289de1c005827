"""The GIL is released while the C++ code runs: another Python thread makes progress during one
long call (with the GIL held it could not run at all until the call returned)."""
import threading
import time

import numpy as np

import fmeanet

PRIOR = fmeanet.Graph.preset("paper-misspecified").tables()


def ticks_during(call):
    """How often the main thread ran in the middle half of `call`, run in another thread."""
    span = {}

    def work():
        span["start"] = time.perf_counter()
        call()
        span["end"] = time.perf_counter()

    ticks = []
    thread = threading.Thread(target=work)
    thread.start()
    while thread.is_alive():
        ticks.append(time.perf_counter())
    thread.join()
    a, b = span["start"], span["end"]
    quarter = (b - a) / 4
    return sum(1 for t in ticks if a + quarter < t < b - quarter), b - a


def test_calibrate_releases_the_gil():
    rng = np.random.default_rng(0)
    n = 20_000
    # Effects reported without modes couple the rows; EM on them takes about 0.5 s here.
    events = {"cause": rng.integers(0, 6, n), "mode": np.full(n, -1),
              "effect": rng.integers(0, 4, n)}
    ticks, seconds = ticks_during(lambda: fmeanet.calibrate(PRIOR, events, coupled_solve="em"))
    assert seconds > 0.02
    assert ticks > 100, (ticks, seconds)


def test_forward_and_step_release_the_gil():
    belief = np.full((400_000, 6), 1 / 6)
    ticks, seconds = ticks_during(lambda: fmeanet.forward(PRIOR, belief))
    assert ticks > 100, (ticks, seconds)
    env = fmeanet.VecEnv({"width": 20, "height": 20}, 256, 1)
    actions = np.random.default_rng(1).integers(0, 5, (40, 256, 5), dtype=np.int32)

    def steps():
        for a in actions:
            env.step(a)
    ticks, seconds = ticks_during(steps)
    assert ticks > 100, (ticks, seconds)
