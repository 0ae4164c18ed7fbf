#!/usr/bin/env python3
"""Where lookahead wins and where it loses: the episodes of an `asv eval` run grouped by how far
the scenario's oil lies from the vessel's start, each group's mean final nRMSE of uncertainty
greedy and the lookahead planners' difference from it.

Usage: results/ablation/by_oil_distance.py RUN_DIR [RUN_DIR ...] [--fields FIELDS_DIR]  ->
markdown on stdout. Each RUN_DIR holds episodes.csv(.gz) of a run with the ensemble (e.g. `asv
eval --models ensemble --policies uncertainty_greedy,orienteering,mcts --episodes 210
--seed-base 8589934692`); together they must hold uncertainty greedy, orienteering and MCTS, a
later run's episodes of a policy replacing an earlier one's (`OFF_DIR ON_DIR`: greedy from the
first, the lookahead planners from the second). Each scenario's true field is written by `asv
scenario` (target/release/asv, the default scenario parameters) into FIELDS_DIR (default
/tmp/oil_fields) once. The oil is the cells whose concentration exceeds 0.05 (the IoU's tau);
its distance is the nearest such cell's from the start (50, 50). Differences are paired by
scenario, ± the standard error of their mean; "ratio" is the ratio of the group's means minus 1.
Needs numpy (the test venv has it).
"""
import csv
import gzip
import math
import pathlib
import subprocess
import sys

import numpy as np

args = sys.argv[1:]
fields = pathlib.Path("/tmp/oil_fields")
if "--fields" in args:
    k = args.index("--fields")
    fields = pathlib.Path(args[k + 1])
    del args[k:k + 2]
if not args:
    sys.exit(__doc__)
runs = [pathlib.Path(a) for a in args]
run = " + ".join(str(r) for r in runs)
asv = pathlib.Path(__file__).resolve().parents[2] / "target/release/asv"
START = (50, 50)
TAU = 0.05
POLICIES = ("uncertainty_greedy", "orienteering", "mcts")
BANDS = ((0, 10), (10, 20), (20, 30), (30, 200))

final = {}
for r in runs:
    path = r / "episodes.csv"
    opener = (lambda: open(path)) if path.exists() else (lambda: gzip.open(f"{path}.gz", "rt"))
    mine = {}
    with opener() as f:
        for row in csv.DictReader(f):
            if row["model"] == "ensemble" and row["policy"] in POLICIES:
                mine[(row["policy"], int(row["seed"]))] = float(row["nrmse"])
    final.update(mine)
seeds = sorted({s for p, s in final if all((q, s) in final for q in POLICIES)})
if not seeds:
    sys.exit(f"by_oil_distance: no scenario of {run} has all of {', '.join(POLICIES)}")

fields.mkdir(parents=True, exist_ok=True)
distance = {}
for s in seeds:
    npy = fields / f"{s}.npy"
    if not npy.exists():
        subprocess.run([str(asv), "scenario", "--seed", str(s), "--out", str(npy)], check=True,
                       stdout=subprocess.DEVNULL)
    rows, cols = np.nonzero(np.load(npy) > TAU)
    distance[s] = float(np.min(np.hypot(rows - START[0], cols - START[1]))) if len(rows) else math.inf


def stats(group, policy):
    d = [final[(policy, s)] - final[("uncertainty_greedy", s)] for s in group]
    n = len(d)
    mean = sum(d) / n
    se = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1) / n) if n > 1 else float("nan")
    greedy = sum(final[("uncertainty_greedy", s)] for s in group) / n
    return f"{mean:+.3f} ± {se:.3f} ({(greedy + mean) / greedy - 1:+.1%})"


print(f"{len(seeds)} scenarios of {run} (seeds {seeds[0]} .. {seeds[-1]})\n")
print("| nearest oil from the start [cells] | scenarios | uncertainty greedy | orienteering minus"
      " greedy (ratio) | MCTS minus greedy (ratio) |")
print("|---|---|---|---|---|")
groups = [(f"{lo} - {hi}" if hi < 200 else f">= {lo}", [s for s in seeds if lo <= distance[s] < hi])
          for lo, hi in BANDS]
groups += [("< 20", [s for s in seeds if distance[s] < 20]),
           (">= 20", [s for s in seeds if distance[s] >= 20]),
           ("all", seeds)]
for name, group in groups:
    if group:
        greedy = sum(final[("uncertainty_greedy", s)] for s in group) / len(group)
        print(f"| {name} | {len(group)} | {greedy:.4f} | {stats(group, 'orienteering')} |"
              f" {stats(group, 'mcts')} |")
