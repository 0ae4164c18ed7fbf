#!/usr/bin/env python3
"""The lookahead planners against uncertainty greedy over several `asv eval` runs pooled: each
planner's mean final nRMSE with the ensemble, greedy's on the same scenarios, and the ratio of the
means minus 1 ± its bootstrap standard error over the scenarios (2000 resamples, seeded), as the
claims table of RESULTS.md.

Usage: results/ablation/vs_greedy.py SET [SET ...]  -> markdown on stdout. A SET is RUN_DIR (a run
holding uncertainty greedy, orienteering and MCTS) or GREEDY_DIR:LOOKAHEAD_DIR (greedy from the
first, the lookahead planners from the second, e.g. results/search_first/s100/off:
results/search_first/s100/on). Each RUN_DIR holds episodes.csv or episodes.csv.gz. Sets must
not share a scenario.
"""
import csv
import gzip
import math
import pathlib
import random
import sys

LOOKAHEAD = ("orienteering", "mcts")


def finals(run):
    """{(policy, seed): final nRMSE} of the ensemble's episodes in run directory `run`."""
    path = pathlib.Path(run) / "episodes.csv"
    opener = (lambda: open(path)) if path.exists() else (lambda: gzip.open(f"{path}.gz", "rt"))
    last = {}
    with opener() as f:
        for row in csv.DictReader(f):
            if row["model"] == "ensemble":
                last[(row["policy"], row["seed"])] = float(row["nrmse"])
    return last


if len(sys.argv) < 2:
    sys.exit(__doc__)
greedy, ahead = {}, {}
for spec in sys.argv[1:]:
    first, _, second = spec.partition(":")
    a = finals(first)
    b = finals(second) if second else a
    seeds = {s for p, s in a if p == "uncertainty_greedy"}
    if seeds & set(greedy):
        sys.exit(f"vs_greedy: {spec} shares scenarios with an earlier set")
    for s in seeds:
        greedy[s] = a[("uncertainty_greedy", s)]
        for p in LOOKAHEAD:
            if (p, s) not in b:
                sys.exit(f"vs_greedy: {spec} has no {p} episode for seed {s}")
            ahead[(p, s)] = b[(p, s)]

seeds = sorted(greedy, key=int)
print(f"{len(seeds)} scenarios (seeds {seeds[0]} .. {seeds[-1]}, not all consecutive if sets skip)")
print()
print("| policy | mean nRMSE | uncertainty greedy's | ratio - 1 ± SE |")
print("|---|---|---|---|")
for p in LOOKAHEAD:
    x = [ahead[(p, s)] for s in seeds]
    y = [greedy[s] for s in seeds]
    rng = random.Random(0)
    boot = []
    for _ in range(2000):
        idx = [rng.randrange(len(seeds)) for _ in seeds]
        boot.append(sum(x[i] for i in idx) / sum(y[i] for i in idx) - 1)
    mean = sum(boot) / len(boot)
    se = math.sqrt(sum((v - mean) ** 2 for v in boot) / (len(boot) - 1))
    ratio = sum(x) / sum(y) - 1
    print(f"| {p} | {sum(x) / len(x):.4f} | {sum(y) / len(y):.4f} | {100 * ratio:+.1f} % ± {100 * se:.1f} |")
