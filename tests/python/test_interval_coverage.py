"""Issue 29's targets, by simulation: on the documented path (simulate-events' defaults, 5% of
the events audited; calibrate's defaults, no accuracy given) the 95% intervals cover the truth,
for the paper's graph and two of other shapes, at diagnostic accuracy 0.8, 0.9 and 0.99
(scripts/interval_coverage.py, whose table docs/RESULTS.md shows; 20 logs per cell, about 3 s).

Asserted where it was measured to hold: 93-97% at 20,000 events in every cell. At 3,000 events
the Laplace approximation itself falls short in two cells (92.3% and 92.9%, and as much with the
true accuracy given), so there every cell must be at least 92% and the paper's within 93-97%.
The largest entry error is no worse than with the true accuracy given (within 0.005)."""
import sys

import pytest

from conftest import SOURCE_DIR

sys.path.insert(0, str(SOURCE_DIR / "scripts"))
import interval_coverage as study  # noqa: E402

GRAPHS = study.graphs()


@pytest.mark.parametrize("graph", range(len(GRAPHS)), ids=[g[0] for g in GRAPHS])
@pytest.mark.parametrize("accuracy", [0.8, 0.9, 0.99])
@pytest.mark.parametrize("events", [3000, 20000])
def test_documented_path_covers(graph, accuracy, events):
    name, truth, prior = GRAPHS[graph]
    coverage, checked, error, error_given = study.measure(
        truth, prior, accuracy, events, logs=20, audit_fraction=0.05)
    assert checked >= 400
    if events == 20000 or graph == 0:
        assert 0.93 <= coverage <= 0.97, f"{name}, accuracy {accuracy}: {coverage:.3f}"
    else:
        assert 0.92 <= coverage <= 0.97, f"{name}, accuracy {accuracy}: {coverage:.3f}"
    assert error <= error_given + 0.005, (error, error_given)


def test_without_audits_the_intervals_are_too_narrow():
    # The reason for the audits: taken as right, a diagnostic right 80% of the time (98% after
    # the gate is not 100%) leaves 20,000-event intervals far too narrow on the paper's graph.
    name, truth, prior = GRAPHS[0]
    coverage, _, _, _ = study.measure(truth, prior, 0.8, 20000, logs=10, audit_fraction=0.0)
    assert coverage < 0.8, f"{name}: {coverage:.3f}"
