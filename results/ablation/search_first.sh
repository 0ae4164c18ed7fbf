#!/usr/bin/env bash
# `search_until_oil` (MCTS and orienteering fly uncertainty greedy's legs until a reading shows
# oil) against the shipped planners, on test scenarios beyond the first 100: the 210 of
# RESULTS.md's "Where lookahead wins" (seeds 2^33 + 100 .. 309) to decide, 100 more (2^33 + 310
# .. 409) to confirm. RESULTS.md, "Search first, then plan ahead". Usage:
# results/ablation/search_first.sh [OUT [WEIGHTS_DIR]] (default /tmp/search_first,
# models/ensemble), then results/ablation/paired.py OUT/s210 off orienteering,mcts (each policy
# alone too; OUT/s100 likewise).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/search_first}"
weights="${2:-models/ensemble}"
asv=target/release/asv
mkdir -p "$out"

# run SET EPISODES SEED_OFFSET NAME VALUE POLICIES
run() {
    local set=$1 episodes=$2 offset=$3 name=$4 value=$5 policies=$6 dir="$out/params_$4"
    [ -e "$out/$set/$name/summary.json" ] && return
    rm -rf "$dir"
    cp -r params "$dir"
    sed -i -E "s|^( +)weights_dir: [^ #]+|\1weights_dir: ${weights}|" "$dir/field_estimator.yaml"
    sed -i -E "s/^( +)search_until_oil: [^ #]+/\1search_until_oil: ${value}/" "$dir/planner.yaml"
    grep -qE "^ +search_until_oil: ${value}( |$)" "$dir/planner.yaml" || {
        echo "search_first: could not set search_until_oil in $dir/planner.yaml" >&2
        exit 1
    }
    mkdir -p "$out/$set"
    echo "search_first: $set $name"
    "$asv" eval --params "$dir" --models ensemble --policies "$policies" --episodes "$episodes" \
        --seed-base $(( (1 << 33) + offset )) --out "$out/$set/$name" > "$out/$set/$name.log" 2>&1
}

case "${SET:-s210}" in
    s210)
        run s210 210 100 off false uncertainty_greedy,orienteering,mcts
        run s210 210 100 on true orienteering,mcts ;;
    s100)
        run s100 100 310 off false uncertainty_greedy,orienteering,mcts
        run s100 100 310 on true orienteering,mcts ;;
    *) echo "search_first: SET must be s210 or s100" >&2; exit 2 ;;
esac
