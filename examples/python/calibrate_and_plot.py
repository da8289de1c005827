#!/usr/bin/env python3
"""Calibrate a mis-specified prior from an event log and plot the tables before and after.

  PYTHONPATH=build/python python3 examples/python/calibrate_and_plot.py \
      [--events log.jsonl] [--prior paper-misspecified] [--truth paper-true] [--out tables.png]

Without --events, 5,000 events are drawn from the truth (as `fmeanet simulate-events` would).
The figure (matplotlib, Debian's python3-matplotlib) shows P(M|C) and P(E|M) of the prior, the
calibrated tables and the truth; without matplotlib the tables are printed instead.
"""
import argparse

import numpy as np

import fmeanet


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--events", help="JSONL event log (default: simulated from --truth)")
    p.add_argument("--prior", default="paper-misspecified", help="graph file or preset")
    p.add_argument("--truth", default="paper-true", help="graph file or preset")
    p.add_argument("--n", type=int, default=5000, help="events to simulate without --events")
    p.add_argument("--out", default="calibration.png", help="figure to write")
    a = p.parse_args()

    prior = fmeanet.Graph.load_or_preset(a.prior).tables()
    truth = fmeanet.Graph.load_or_preset(a.truth).tables()
    events = a.events or fmeanet.simulate_events(truth, a.n, seed=1)
    graph, report = fmeanet.calibrate(prior, events, reference=truth, prior_strength=20.0)
    print(report)
    calibrated = graph.tables()
    print(f"max |prior - truth| {report.prior_to_reference.max_abs:.3f} -> "
          f"max |calibrated - truth| {report.to_reference.max_abs:.3f}")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed (apt-get install python3-matplotlib): the tables as text")
        for name, t in (("prior", prior), ("calibrated", calibrated), ("truth", truth)):
            print(f"== {name}\n{t.to_text()}")
        return

    fig, axes = plt.subplots(2, 3, figsize=(12, 7), constrained_layout=True)
    for col, (name, t) in enumerate((("prior", prior), ("calibrated", calibrated),
                                     ("truth", truth))):
        for row, (table, rows, cols, label) in enumerate((
                (t.w_cm, t.cause_ids, t.mode_ids, "P(mode | cause)"),
                (t.w_me, t.mode_ids, t.effect_ids, "P(effect | mode)"))):
            ax = axes[row, col]
            im = ax.imshow(np.asarray(table), vmin=0.0, vmax=1.0, cmap="viridis")
            ax.set_title(f"{name}: {label}")
            ax.set_xticks(range(len(cols)), cols, rotation=45, ha="right", fontsize=7)
            ax.set_yticks(range(len(rows)), rows, fontsize=7)
    fig.colorbar(im, ax=axes, shrink=0.6)
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
