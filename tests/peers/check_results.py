#!/usr/bin/env python3
"""Independent check of an `asv eval` run's tables: Table I (per model, every policy's episodes
pooled: the median and the mean ± population std of the final nRMSE) and Table II (per policy,
the ensemble's episodes: the mean ± population std of the final nRMSE and of the final IoU)
recomputed with numpy from the run's episodes.csv(.gz), one row per decision step, the last step
of each episode its final value.

Usage: check_results.py RUN_DIR  -> JSON on stdout: {"table1": {model: [median, mean, std]},
"table2": {policy: [nrmse_mean, nrmse_std, iou_mean, iou_std]}, "episodes": count}.
"""
import csv
import gzip
import json
import pathlib
import sys

import numpy as np

run = pathlib.Path(sys.argv[1])
path = run / "episodes.csv"
opener = (lambda: open(path)) if path.exists() else (lambda: gzip.open(f"{path}.gz", "rt"))
last = {}
with opener() as f:
    for row in csv.DictReader(f):
        key = (row["model"], row["policy"], int(row["episode"]))
        step = int(row["step"])
        if key not in last or step > last[key][0]:
            last[key] = (step, float(row["nrmse"]), float(row["iou"]))

table1 = {}
for model in sorted({m for m, _, _ in last}):
    v = np.array([n for (m, _, _), (_, n, _) in last.items() if m == model])
    table1[model] = [float(np.median(v)), float(v.mean()), float(v.std())]
table2 = {}
for policy in sorted({p for m, p, _ in last if m == "ensemble"}):
    n = np.array([x for (m, p, _), (_, x, _) in last.items() if m == "ensemble" and p == policy])
    i = np.array([y for (m, p, _), (_, _, y) in last.items() if m == "ensemble" and p == policy])
    table2[policy] = [float(n.mean()), float(n.std()), float(i.mean()), float(i.std())]
print(json.dumps({"table1": table1, "table2": table2, "episodes": len(last)}))
