#!/usr/bin/env python3
"""The table of results/ablation/mcts_legs.sh (stdlib only).

Usage: results/ablation/mcts_legs_table.py [OUT] -> markdown on stdout: per legs variant, its
MCTS mean final nRMSE on each scenario set and on both, and its mean paired difference (± the
standard error of the mean difference) from uncertainty greedy, the compass MCTS and orienteering
on the same scenarios (s60's base: results/mcts_candidates, the shipped settings of 2026-12-21).
"""
import csv
import gzip
import math
import pathlib
import sys

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/mcts_legs")
root = pathlib.Path(__file__).resolve().parents[1]


def finals(run, policy):
    """{seed: final nRMSE} of `policy` with the ensemble in run directory `run`."""
    path = run / "episodes.csv"
    opener = (lambda: open(path)) if path.exists() else (lambda: gzip.open(f"{path}.gz", "rt"))
    last = {}
    with opener() as f:
        for row in csv.DictReader(f):
            if row["policy"] == policy and row["model"] == "ensemble":
                last[row["seed"]] = float(row["nrmse"])
    return last


base = {
    "s60": {
        "greedy": finals(root / "mcts_candidates/shipped", "uncertainty_greedy"),
        "compass": finals(root / "mcts_candidates/shipped", "mcts"),
        "orienteering": finals(root / "mcts_candidates/orienteering", "orienteering"),
    },
    "s30": {
        "greedy": finals(out / "s30/base", "uncertainty_greedy"),
        "compass": finals(out / "s30/base", "mcts"),
        "orienteering": finals(out / "s30/base", "orienteering"),
    },
}


def paired(a, b):
    seeds = sorted(set(a) & set(b))
    d = [a[s] - b[s] for s in seeds]
    n = len(d)
    mean = sum(d) / n
    sd = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1)) if n > 1 else 0.0
    return f"{mean:+.4f} ± {sd / math.sqrt(n):.4f}"


def mean(v):
    return sum(v.values()) / len(v)


names = sorted({p.parent.name for p in out.glob("s*/*/summary.json")} - {"base"})
print("| legs variant | s60 MCTS | s30 MCTS | both (90) | vs uncertainty greedy (90) | vs compass MCTS (90) | vs orienteering (90) |")
print("|---|---|---|---|---|---|---|")
for ref in ["greedy", "compass", "orienteering"]:
    both = {**{f"a{k}": v for k, v in base["s60"][ref].items()}, **{f"b{k}": v for k, v in base["s30"][ref].items()}}
    print(f"| ({ref}) | {mean(base['s60'][ref]):.4f} | {mean(base['s30'][ref]):.4f} | {mean(both):.4f} | | | |")
for name in names:
    runs = {s: finals(out / s / name, "mcts") for s in ["s60", "s30"] if (out / s / name / "summary.json").exists()}
    cells = [f"{mean(runs[s]):.4f}" if s in runs else "" for s in ["s60", "s30"]]
    if len(runs) == 2:
        both = {**{f"a{k}": v for k, v in runs["s60"].items()}, **{f"b{k}": v for k, v in runs["s30"].items()}}
        diffs = []
        for ref in ["greedy", "compass", "orienteering"]:
            b = {**{f"a{k}": v for k, v in base["s60"][ref].items()}, **{f"b{k}": v for k, v in base["s30"][ref].items()}}
            diffs.append(paired(both, b))
        print(f"| {name} | {cells[0]} | {cells[1]} | {mean(both):.4f} | {' | '.join(diffs)} |")
    else:
        s = "s60"
        diffs = [paired(runs[s], base[s][ref]) + " (s60)" for ref in ["greedy", "compass", "orienteering"]]
        print(f"| {name} | {cells[0]} | {cells[1]} | | {' | '.join(diffs)} |")
