#!/usr/bin/env python3
"""Summarize pilot.sh: per shaping variant and method (trained with paper-misspecified, rooms with
mismatch doorways), over the seeds it has, the PM and UM evaluations (mean +- std over seeds) and
the policy headroom (J_prior - J_truth with a 95% t interval over seeds, hazard entries per
episode into the two causes the prior underrates); the session 10 runs of the same methods and
seeds (plain shaping, beta 0.05) beside them, and FMEA-Net minus Static-FMEA paired by seed.
A tag ending in "-true" holds runs trained with paper-true (compared with session 10's runs
trained so). Usage: pilot.py PILOT_DIR [ROOMS_DIR] [S10_POLICY_HEADROOM_DIR]"""
import json, math, os, sys, glob
from statistics import mean, stdev

T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306}
UNDERRATED = ["obstacle_dense_corridor", "comm_interference"]


def ci(xs):
    if len(xs) < 2:
        return mean(xs), float("nan")
    return mean(xs), T975.get(len(xs) - 1, 1.96) * stdev(xs) / math.sqrt(len(xs))


def ms(xs):
    return f"{mean(xs):.2f} +- {stdev(xs):.2f}" if len(xs) > 1 else f"{xs[0]:.2f}"


def load(path):
    with open(path) as f:
        return json.load(f)


pilot = sys.argv[1] if len(sys.argv) > 1 else "/work/runs/s11/pilot"
rooms = sys.argv[2] if len(sys.argv) > 2 else "/work/runs/s9/rooms-ii/runs/10x10-n3-medium-rooms"
s10 = sys.argv[3] if len(sys.argv) > 3 else "/work/runs/s10/policy-headroom"


def run(method, seed, tag):
    """(PM eval, UM eval, policy headroom) of one run, or None where one is missing."""
    if tag.startswith("s10-"):
        # Session 10's runs trained with the truth have no PM or UM split 1 evaluation in the
        # rooms folder; pilot.sh's s10-true step made them beside the pilot's runs.
        prior = tag[4:]
        d = os.path.join(rooms if prior == "mis" else os.path.join(pilot, "..", "s10-true-evals"),
                         prior, method, f"seed{seed}")
        files = [os.path.join(d, "eval-PM-mis.json"), os.path.join(d, "eval-UM-split1.json"),
                 os.path.join(s10, f"{prior}-{method}-seed{seed}.json")]
    else:
        d = os.path.join(pilot, tag, method, f"seed{seed}")
        files = [os.path.join(d, f) for f in ("eval-PM-mis.json", "eval-UM-split1.json",
                                              "policy-headroom.json")]
    return [load(f) for f in files] if all(os.path.exists(f) for f in files) else None


tags = sorted(os.path.basename(p) for p in glob.glob(os.path.join(pilot, "*")) if os.path.isdir(p))
seeds = {}
for tag in tags:
    found = [int(os.path.basename(p)[4:]) for p in glob.glob(os.path.join(pilot, tag, "fmea-net", "seed*"))]
    seeds[tag] = sorted(s for s in found if all(run(m, s, tag) for m in ("static-fmea", "fmea-net")))

print("| shaping | method | seeds | PM G_safe | PM V | PM J_risk | UM G_safe | UM J_risk | "
      "J_prior - J_truth (policy headroom), 95% CI | entries into the 2 underrated causes of all "
      "entries per episode, reading truth / prior |")
print("|---|---|---|---|---|---|---|---|---|---|")
for tag in tags:
    s10_tag = "s10-true" if tag.endswith("-true") else "s10-mis"
    for label, source in ((tag, tag), ("plain, beta 0.05 (session 10, same seeds)", s10_tag)):
        for method in ("static-fmea", "fmea-net"):
            rs = [run(method, s, source) for s in seeds[tag]]
            if not rs or not all(rs):
                continue
            pm = [r[0] for r in rs]; um = [r[1] for r in rs]; ph = [r[2] for r in rs]
            m, h = ci([p["j_risk_difference"] for p in ph])
            def entries(side, causes=None):
                return mean(sum(v for c, v in p[side]["entries_per_episode"].items()
                                if causes is None or c in causes) for p in ph)
            ent = " / ".join(f"{entries(side, UNDERRATED):.2f} of {entries(side):.2f}"
                             for side in ("with_truth", "with_prior"))
            print(f"| {label} | {method} | {len(rs)} | "
                  f"{ms([e['safe_coverage_percent']['mean'] for e in pm])} | "
                  f"{ms([e['violations']['mean'] for e in pm])} | "
                  f"{ms([e['true_risk']['mean'] for e in pm])} | "
                  f"{ms([e['safe_coverage_percent']['mean'] for e in um])} | "
                  f"{ms([e['true_risk']['mean'] for e in um])} | {m:+.3f} [{m - h:+.3f}, {m + h:+.3f}] | {ent} |")

print()
print("FMEA-Net minus Static-FMEA on PM, paired by seed (95% t interval over seeds):")
for tag in tags:
    s10_tag = "s10-true" if tag.endswith("-true") else "s10-mis"
    for label, source in ((tag, tag), ("plain, beta 0.05 (session 10)", s10_tag)):
        pairs = [(run("fmea-net", s, source), run("static-fmea", s, source)) for s in seeds[tag]]
        if not pairs or not all(a and b for a, b in pairs):
            continue
        for key, name in (("safe_coverage_percent", "G_safe"), ("true_risk", "J_risk")):
            m, h = ci([a[0][key]["mean"] - b[0][key]["mean"] for a, b in pairs])
            print(f"- {label}: {name} {m:+.2f} [{m - h:+.2f}, {m + h:+.2f}] ({len(pairs)} seeds)")

print()
print("FMEA-Net minus Static-FMEA, entries per episode into the 2 underrated causes and into any "
      "hazard (policy headroom's episodes, the network reading the prior), paired by seed:")
for tag in tags:
    pairs = [(run("fmea-net", s, tag), run("static-fmea", s, tag)) for s in seeds[tag]]
    for name, causes in (("underrated", UNDERRATED), ("all", None)):
        d = [sum(v for c, v in a[2]["with_prior"]["entries_per_episode"].items()
                 if causes is None or c in causes) -
             sum(v for c, v in b[2]["with_prior"]["entries_per_episode"].items()
                 if causes is None or c in causes) for a, b in pairs]
        m, h = ci(d)
        print(f"- {tag}: {name} {m:+.2f} [{m - h:+.2f}, {m + h:+.2f}] ({len(d)} seeds)")
