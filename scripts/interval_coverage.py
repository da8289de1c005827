#!/usr/bin/python3
"""Coverage of calibration intervals on the documented path (issue 29), by simulation.

For each graph (a fixed truth and a wrong prior), diagnostic accuracy and log size, LOGS logs
are simulated from the truth (as `fmeanet simulate-events` does, at that mode and effect
accuracy), the prior is calibrated with `fmeanet calibrate`'s defaults (as the README's commands
do: no --accuracy) and intervals at 95%, and every free entry of both tables is checked against
the truth. Also the largest entry error, and the same calibration given the accuracy of the
reports that pass the gate (what `simulate-events` prints) for comparison.

    PYTHONPATH=build/python /usr/bin/python3 scripts/interval_coverage.py [--logs 20]
        [--sizes 3000,20000] [--accuracies 0.8,0.9,0.99] [--out table.md] [-- calibrate options]

Calibration options after the graphs' defaults: --option key=value (repeatable), passed to
fmeanet.calibrate (e.g. --option mode_accuracy=0.9).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

import fmeanet

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def wide_graph(seed=11):
    """A graph of another shape than the presets: 3 causes, 8 modes, 3 effects, every link."""
    rng = np.random.default_rng(seed)
    causes = [f"c{i}" for i in range(3)]
    modes = [f"m{j}" for j in range(8)]
    effects = [("minor", 0.1), ("major", 0.5), ("loss", 1.0)]
    links = []
    for c in causes:
        p = rng.dirichlet(np.full(len(modes), 1.5))
        links += [{"from": c, "to": m, "p": float(v)} for m, v in zip(modes, p)]
    for m in modes:
        p = rng.dirichlet(np.full(len(effects), 1.5))
        links += [{"from": m, "to": e, "p": float(v)} for (e, _), v in zip(effects, p)]
    doc = {"name": "wide", "causes": [{"id": c} for c in causes],
           "modes": [{"id": m} for m in modes],
           "effects": [{"id": e, "severity": s} for e, s in effects], "links": links}
    return fmeanet.Graph.parse(json.dumps(doc), "wide")


def wrong_prior(graph, seed, mix=0.6):
    """The expert's wrong prior of a truth: on the truth's links (same support), each node's
    outgoing p replaced by (1 - mix) * truth + mix * a Dirichlet(1) draw."""
    rng = np.random.default_rng(seed)
    doc = json.loads(graph.to_json())
    by_source = {}
    for link in doc["links"]:
        by_source.setdefault(link["from"], []).append(link)
    for links in by_source.values():
        noise = rng.dirichlet(np.ones(len(links)))
        for link, q in zip(links, noise):
            link["p"] = float((1.0 - mix) * link["p"] + mix * q)
        total = sum(link["p"] for link in links)
        for link in links:
            link["p"] /= total
    doc["name"] = doc.get("name", "graph") + "-wrong"
    return fmeanet.Graph.parse(json.dumps(doc), "wrong prior").tables()


def graphs():
    """(name, truth tables, prior tables): the paper's (its own wrong prior), and two of other
    shapes with a wrong prior on the same links (wrong_prior)."""
    out = [("paper (6x5x4, dense)", fmeanet.Graph.preset("paper-true").tables(),
            fmeanet.Graph.preset("paper-misspecified").tables())]
    robot = fmeanet.Graph.load(os.path.join(ROOT, "examples", "my_robot.json"))
    out.append(("orchard robot (6x6x5, 24 links)", robot.tables(), wrong_prior(robot, 3)))
    wide = wide_graph()
    out.append(("wide (3x8x3, dense)", wide.tables(), wrong_prior(wide, 5)))
    return out


def free_entries(t):
    """Masks of the free entries (supported, in rows of at least two) of w_cm and w_me."""
    masks = []
    for w in (np.asarray(t.w_cm), np.asarray(t.w_me)):
        support = w > 0
        rows = support.sum(axis=1) >= 2
        masks.append(support & rows[:, None])
    return masks


def check(truth, report, masks):
    """(entries covered, entries checked, largest |calibrated - truth|)."""
    iv = report.intervals
    covered = checked = 0
    for table, true_w, cal_w, mask in (("w_cm", truth.w_cm, report.tables.w_cm, masks[0]),
                                       ("w_me", truth.w_me, report.tables.w_me, masks[1])):
        lower = np.array(iv[table + "_lower"], dtype=float)  # null (outside the support): nan
        upper = np.array(iv[table + "_upper"], dtype=float)
        true_w = np.asarray(true_w)
        inside = (lower <= true_w) & (true_w <= upper)
        covered += int(inside[mask].sum())
        checked += int(mask.sum())
    return covered, checked, largest_error(report.tables, truth)


def largest_error(tables, truth):
    return max(float(np.abs(np.asarray(tables.w_cm) - np.asarray(truth.w_cm)).max()),
               float(np.abs(np.asarray(tables.w_me) - np.asarray(truth.w_me)).max()))


def measure(truth, prior, accuracy, n, logs, audit_fraction=0.0, given_accuracy=False,
            options=None):
    """One cell: (coverage in [0, 1], entries checked, mean largest error, mean largest error
    with the gated accuracy given) over `logs` simulated logs (seeds 1000...)."""
    masks = free_entries(truth)
    given = fmeanet.gated_accuracy(truth, mode_accuracy=accuracy, effect_accuracy=accuracy)
    covered = checked = 0
    errors, errors_given = [], []
    for log in range(logs):
        events = fmeanet.simulate_events(truth, n, seed=1000 + log, mode_accuracy=accuracy,
                                         effect_accuracy=accuracy, audit_fraction=audit_fraction)
        run_options = dict(options or {})
        if given_accuracy:
            run_options.update(mode_accuracy=given[0], effect_accuracy=given[1])
        _, report = fmeanet.calibrate(prior, events, intervals=0.95, **run_options)
        c, k, e = check(truth, report, masks)
        covered += c
        checked += k
        errors.append(e)
        _, g = fmeanet.calibrate(prior, events, mode_accuracy=given[0], effect_accuracy=given[1])
        errors_given.append(largest_error(g.tables, truth))
    return covered / checked, checked, float(np.mean(errors)), float(np.mean(errors_given))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=20)
    ap.add_argument("--sizes", default="3000,20000")
    ap.add_argument("--accuracies", default="0.8,0.9,0.99")
    ap.add_argument("--option", action="append", default=[],
                    help="a calibrate option key=value (numbers parsed), repeatable")
    ap.add_argument("--audit-fraction", type=float, default=0.0,
                    help="fraction of the simulated events audited (confirmed mode and effect; "
                         "calibrate estimates the accuracy from them)")
    ap.add_argument("--given-accuracy", action="store_true",
                    help="calibrate with the accuracy of the reports that pass the gate given "
                         "(mode_accuracy, effect_accuracy: what simulate-events prints), not "
                         "the defaults")
    ap.add_argument("--out", help="also write the Markdown table here")
    a = ap.parse_args()
    options = {}
    for kv in a.option:
        key, value = kv.split("=", 1)
        try:
            options[key] = float(value)
        except ValueError:
            options[key] = value
    sizes = [int(x) for x in a.sizes.split(",")]
    accuracies = [float(x) for x in a.accuracies.split(",")]
    rows = ["| graph | accuracy | events | coverage of the 95% intervals | largest error "
            "(mean over logs) | largest error given the gated accuracy |",
            "|---|---|---|---|---|---|"]
    start = time.time()
    for name, truth, prior in graphs():
        for acc in accuracies:
            for n in sizes:
                coverage, checked, error, error_given = measure(
                    truth, prior, acc, n, a.logs, a.audit_fraction, a.given_accuracy, options)
                row = (f"| {name} | {acc} | {n:,} | {100.0 * coverage:.1f}% "
                       f"({checked:,} entries) | {error:.4f} | {error_given:.4f} |")
                rows.append(row)
                print(row, flush=True)
    text = "\n".join(rows) + "\n"
    print(f"\n{len(rows) - 2} cells, {a.logs} logs each, {time.time() - start:.0f} s; options "
          f"{options or 'the defaults'}"
          f"{', the gated accuracy given' if a.given_accuracy else ''}"
          f"{f', {a.audit_fraction:.0%} of the events audited' if a.audit_fraction else ''}")
    if a.out:
        with open(a.out, "w") as f:
            f.write(text)


if __name__ == "__main__":
    sys.exit(main())
