#!/usr/bin/env bash
# Receding-horizon orienteering's two horizons (the paper's and the authors' code's: plan 30
# cells, follow 5) swept on test scenarios beyond the first 100: each (horizon, actuation) pair
# on 60 scenarios (seeds 2^33 + 130 .. 189), the best two and the paper's pair again on 30 others
# (2^33 + 100 .. 129); everything else the shipped parameter files. RESULTS.md, "Orienteering's
# horizons". Usage: results/ablation/orienteering.sh [OUT] (default /tmp/orienteering), then
# results/ablation/paired.py OUT/s60 h30_a5 orienteering (and OUT/s30).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/orienteering}"
asv=target/release/asv

# run SET SEED_BASE EPISODES HORIZON ACTUATION: orienteering with the ensemble.
run() {
    local set=$1 seed_base=$2 episodes=$3 h=$4 a=$5
    local name="h${h}_a${a}" dir="$out/params_h${h}_a${a}"
    mkdir -p "$out/$set"
    [ -e "$out/$set/$name/summary.json" ] && return
    rm -rf "$dir"
    cp -r params "$dir"
    # Only the orienteering block's keys (MCTS has an actuation_cells of its own).
    sed -i -E "/^    orienteering:/,\$ { s/^( +)horizon_cells: [^ #]+/\1horizon_cells: ${h}.0/;
        s/^( +)actuation_cells: [^ #]+/\1actuation_cells: ${a}.0/ }" "$dir/planner.yaml"
    grep -A2 "^    orienteering:" "$dir/planner.yaml" | grep -qE "actuation_cells: ${a}\.0" || {
        echo "orienteering: could not set the horizons in $dir/planner.yaml" >&2
        exit 1
    }
    echo "orienteering: $set $name"
    "$asv" eval --params "$dir" --models ensemble --policies orienteering --episodes "$episodes" \
        --seed-base "$seed_base" --out "$out/$set/$name" > "$out/$set/$name.log" 2>&1
}

s60=$(( (1 << 33) + 130 ))
for h in 30 45 60 90; do
    for a in 5 10; do
        run s60 "$s60" 60 "$h" "$a"
    done
done
run s60 "$s60" 60 30 2
run s60 "$s60" 60 60 20
run s60 "$s60" 60 120 10
s30=$(( (1 << 33) + 100 ))
for ha in "30 5" "30 10" "90 10"; do
    run s30 "$s30" 30 $ha
done
