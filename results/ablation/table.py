#!/usr/bin/env python3
"""The ablation table of RESULTS.md from the runs of results/ablation/run.sh (stdlib only).

Usage: results/ablation/table.py OUT_DIR  -> markdown on stdout, one row per variant.
"""
import json
import pathlib
import sys

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "/tmp/ablation")
order = [
    "before", "signal_epistemic_std", "signal_total_std", "rebuild_on_information_map",
    "sampling_track_length", "sampling_longer_axis", "mcts_radius_from_information",
    "mcts_random_rollouts", "mcts_best_mean", "mcts_authors_rules", "defaults_together",
    "mcts_radius_absolute", "first_ensemble", "mcts_radius_max_8", "mcts_discount_0.9",
    "ensemble_upsampling_only", "ensemble_data_only", "ensemble_both_2_epochs", "ensemble_6000_maps", "ensemble_6000_maps_3_epochs", "shipped", "visit_swath", "discount_0.95", "actuation_5", "exploration_0.5",
    # results/ablation/authors_mcts.sh (the authors' preset)
    "disc", "linear_radius", "raw_uct", "fresh_tree", "together",
]
print("| variant | uncertainty greedy | orienteering | MCTS | orienteering vs greedy | MCTS vs greedy | MCTS IoU | MCTS plan ms |")
print("|---|---|---|---|---|---|---|---|")
for name in order:
    f = out / name / "summary.json"
    if not f.exists():
        continue
    s = json.loads(f.read_text())
    r = {x["policy"]: x for x in s["results"]}
    claims = {c["claim"]: c for c in s.get("claims", [])}

    def rel(key):
        c = next((c for k, c in claims.items() if k.startswith(key)), None)
        if c is None:
            return "-"
        return f"{100 * (c['ours_ratio'] - 1):+.1f} % ± {100 * c['ours_ratio_se']:.1f}"

    cell = lambda p: f"{r[p]['nrmse_mean']:.3f}" if p in r else "-"
    print(
        f"| {name} | {cell('uncertainty_greedy')} | {cell('orienteering')} | {cell('mcts')} | "
        f"{rel('orienteering vs')} | {rel('MCTS vs')} | "
        f"{r['mcts']['iou_mean']:.3f} | {r['mcts']['plan_ms_median']:.1f} |"
    )
