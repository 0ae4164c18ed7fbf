#!/usr/bin/env bash
# MCTS with legs (issue 14, session of 2026-12-21): `mcts.actions: legs` with each leg reach and
# discount below, on 60 test scenarios beyond the first 100 and the 30 ablation scenarios (seeds
# 2^33 + 130 .. 2^33 + 189, set `s60`; 2^33 + 100 .. 2^33 + 129, set `s30`), the shipped ensemble.
# s60 compares with uncertainty greedy and the compass MCTS of results/mcts_candidates/shipped;
# s30 runs its own base (uncertainty greedy, compass MCTS, orienteering).
# Usage: results/ablation/mcts_legs.sh [OUT]; then results/ablation/mcts_legs_table.py OUT.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/mcts_legs}"
asv=target/release/asv
mkdir -p "$out/s60" "$out/s30"

# params DIR KEY=VALUE ...: the shipped parameter files with each key (unique in planner.yaml) set.
params() {
    local dir=$1
    shift
    rm -rf "$dir"
    cp -r params "$dir"
    for kv in "$@"; do
        local key=${kv%%=*} value=${kv#*=}
        grep -qE "^ +${key}: " "$dir/planner.yaml" || { echo "no key $key" >&2; exit 1; }
        sed -i -E "s/^( +)${key}: [^ #]+/\1${key}: ${value}/" "$dir/planner.yaml"
    done
}

# run SET NAME POLICIES [KEY=VALUE ...]
run() {
    local set=$1 name=$2 policies=$3
    shift 3
    local seed_base=$(( (1 << 33) + 130 )) episodes=60
    if [ "$set" = s30 ]; then seed_base=$(( (1 << 33) + 100 )); episodes=30; fi
    [ -e "$out/$set/$name/summary.json" ] && { echo "legs: $set/$name done already"; return; }
    params "$out/params_${set}_$name" "$@"
    echo "legs: $set/$name"
    "$asv" eval --params "$out/params_${set}_$name" --models ensemble --policies "$policies" \
        --episodes "$episodes" --seed-base "$seed_base" --out "$out/$set/$name" \
        > "$out/$set/$name.log" 2>&1
}

legs() { run "$1" "$2" mcts actions=legs "${@:3}"; }
for g in 0.80 0.90 0.95 0.97 0.99; do legs s60 "r15_g$g" leg_reach_cells=15.0 leg_discount=$g; done
legs s60 r15_g0.90_grid2 leg_reach_cells=15.0 leg_discount=0.90 leg_grid_cells=2
legs s60 r25_k12_g0.90 leg_reach_cells=25.0 leg_discount=0.90 leg_candidates=12
for g in 0.80 0.90 0.95 0.97; do legs s60 "r30_g$g" leg_reach_cells=30.0 leg_discount=$g; done
legs s60 r40_g0.90 leg_reach_cells=40.0 leg_discount=0.90
run s30 base uncertainty_greedy,mcts,orienteering actions=compass
for g in 0.95 0.97 0.99; do legs s30 "r15_g$g" leg_reach_cells=15.0 leg_discount=$g; done
legs s30 r40_g0.90 leg_reach_cells=40.0 leg_discount=0.90
