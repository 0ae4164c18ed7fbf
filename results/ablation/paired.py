#!/usr/bin/env python3
"""One policy of each candidate against the same policy of a base run, paired by scenario
(stdlib only).

Usage: results/ablation/paired.py OUT_DIR [BASE [POLICY]]  -> markdown on stdout: per run under
OUT_DIR (e.g. of results/ablation/mcts_candidates.sh or orienteering.sh), POLICY's (default
`mcts`) mean final nRMSE, its paired difference from BASE's (default `shipped`) with the standard
error of the mean difference, and the scenarios where it is lower. POLICY may be a comma-separated
list (`orienteering,mcts`): the pairs of all of them pooled, each (policy, scenario) one pair.
"""
import csv
import gzip
import math
import pathlib
import sys

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/mcts_candidates")
base = sys.argv[2] if len(sys.argv) > 2 else "shipped"
policy = sys.argv[3] if len(sys.argv) > 3 else "mcts"
policies = policy.split(",")


def finals(name):
    """{(policy, seed): final nRMSE} of each of `policies` with the ensemble in run `name`."""
    last = {}
    path = out / name / "episodes.csv"
    opener = (lambda: open(path)) if path.exists() else (lambda: gzip.open(f"{path}.gz", "rt"))
    with opener() as f:
        for row in csv.DictReader(f):
            if row["policy"] in policies and row["model"] == "ensemble":
                last[(row["policy"], row["seed"])] = float(row["nrmse"])
    return last


ref = finals(base)
print(f"| candidate | {policy} mean nRMSE | minus {base}'s ± SE | lower on |")
print("|---|---|---|---|")
for d in sorted(p.parent for p in out.glob("*/summary.json")):
    v = finals(d.name)
    seeds = sorted(set(v) & set(ref))
    if not seeds:
        continue
    diffs = [v[s] - ref[s] for s in seeds]
    n = len(diffs)
    mean = sum(diffs) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in diffs) / (n - 1)) if n > 1 else 0.0
    lower = sum(x < 0 for x in diffs)
    print(
        f"| {d.name} | {sum(v[s] for s in seeds) / n:.4f} | {mean:+.4f} ± {sd / math.sqrt(n):.4f} |"
        f" {lower} of {n} |"
    )
