#!/usr/bin/env python3
"""Whether two `asv eval` runs hold the same episode: every row of episode EPISODE (each model,
policy and decision step) of RUN_A and of RUN_B, every column but the timings (plan_ms,
model_ms), compared as the written text.

Usage: same_episodes.py RUN_A RUN_B EPISODE  -> JSON on stdout: {"rows": [in A, in B],
"equal": count, "first_differences": [[key, row in A, row in B], ...] (at most 5)}. Each RUN
holds episodes.csv or episodes.csv.gz.
"""
import csv
import gzip
import json
import pathlib
import sys

TIMINGS = {"plan_ms", "model_ms"}


def episode(run, number):
    path = pathlib.Path(run) / "episodes.csv"
    opener = (lambda: open(path)) if path.exists() else (lambda: gzip.open(f"{path}.gz", "rt"))
    rows = {}
    with opener() as f:
        for row in csv.DictReader(f):
            if row["episode"] == number:
                key = f'{row["model"]}/{row["policy"]}/{row["step"]}'
                rows[key] = {k: v for k, v in row.items() if k not in TIMINGS}
    return rows


a, b = episode(sys.argv[1], sys.argv[3]), episode(sys.argv[2], sys.argv[3])
differ = [[k, a.get(k), b.get(k)] for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
print(json.dumps({"rows": [len(a), len(b)], "equal": sum(a.get(k) == v for k, v in b.items()),
                  "first_differences": differ[:5]}))
