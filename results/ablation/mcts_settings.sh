#!/usr/bin/env bash
# MCTS's leg settings chosen again with the shipped ensemble, on 60 test scenarios beyond every
# set used before (seeds 2^33 + 190 .. 249): the shipped parameter files with one MCTS key changed
# at a time, beside the three uncertainty-driven policies as shipped. RESULTS.md, "MCTS's settings
# with the six-epoch ensemble". Usage: results/ablation/mcts_settings.sh [OUT [WEIGHTS_DIR]]
# (default /tmp/mcts_settings, models/ensemble), then results/ablation/paired.py OUT
# shipped_settings mcts.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/mcts_settings}"
weights="${2:-models/ensemble}"
asv=target/release/asv
mkdir -p "$out"
seed_base=$(( (1 << 33) + 190 ))

# run NAME [KEY=VALUE ...]: the KEYs of planner.yaml's mcts block set to VALUE.
run() {
    local name=$1 dir="$out/params_$1"
    shift
    [ -e "$out/$name/summary.json" ] && return
    rm -rf "$dir"
    cp -r params "$dir"
    sed -i -E "s|^( +)weights_dir: [^ #]+|\1weights_dir: ${weights}|" "$dir/field_estimator.yaml"
    for kv in "$@"; do
        local key=${kv%%=*} value=${kv#*=}
        sed -i -E "/^    mcts:/,/^    orienteering:/ s/^( +)${key}: [^ #]+/\1${key}: ${value}/" "$dir/planner.yaml"
        grep -qE "^ +${key}: ${value}( |$)" "$dir/planner.yaml" || {
            echo "mcts_settings: could not set ${key} in $dir/planner.yaml" >&2
            exit 1
        }
    done
    echo "mcts_settings: $name"
    "$asv" eval --params "$dir" --models ensemble --policies "${POLICIES:-mcts}" --episodes 60 \
        --seed-base "$seed_base" --out "$out/$name" > "$out/$name.log" 2>&1
}

POLICIES=uncertainty_greedy,orienteering,mcts run shipped_settings
run discount_0.8 discount=0.8
run discount_0.95 discount=0.95
run reach_10 leg_reach_cells=10.0
run reach_20 leg_reach_cells=20.0
run leg_discount_0.9 leg_discount=0.9
run leg_discount_0.98 leg_discount=0.98
