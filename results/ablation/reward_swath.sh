#!/usr/bin/env bash
# The lookahead planners' reward over a swath (`reward_halfwidth_cells`, 0 = the cells a move
# crosses, shipped) on test scenarios beyond every set used before: 60 (seeds 2^33 + 250 .. 309)
# to choose, 40 (2^33 + 310 .. 349) to confirm, planning from the start (`search_until_oil: false`,
# as when they were run). RESULTS.md, "A reward over the swath of a move".
# Usage: results/ablation/reward_swath.sh [OUT [WEIGHTS_DIR]] (default /tmp/reward_swath,
# models/ensemble), then results/ablation/paired.py OUT/s60 w0 orienteering,mcts (and one
# policy at a time; OUT/s40 likewise).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/reward_swath}"
weights="${2:-models/ensemble}"
asv=target/release/asv
mkdir -p "$out"

# run SET EPISODES SEED_OFFSET NAME HALFWIDTH: the shipped files with reward_halfwidth_cells set.
run() {
    local set=$1 episodes=$2 offset=$3 name=$4 w=$5 dir="$out/params_$4"
    [ -e "$out/$set/$name/summary.json" ] && return
    rm -rf "$dir"
    cp -r params "$dir"
    sed -i -E "s|^( +)weights_dir: [^ #]+|\1weights_dir: ${weights}|" "$dir/field_estimator.yaml"
    sed -i -E "s/^( +)reward_halfwidth_cells: [^ #]+/\1reward_halfwidth_cells: ${w}/" "$dir/planner.yaml"
    # The runs were made before the search first was the default: planning from the start.
    sed -i -E "s/^( +)search_until_oil: [^ #]+/\1search_until_oil: false/" "$dir/planner.yaml"
    grep -qE "^ +reward_halfwidth_cells: ${w}( |$)" "$dir/planner.yaml" &&
        grep -qE "^ +search_until_oil: false( |$)" "$dir/planner.yaml" || {
        echo "reward_swath: could not set reward_halfwidth_cells and search_until_oil in $dir/planner.yaml" >&2
        exit 1
    }
    mkdir -p "$out/$set"
    echo "reward_swath: $set $name"
    "$asv" eval --params "$dir" --models ensemble --policies "${POLICIES:-orienteering,mcts}" \
        --episodes "$episodes" --seed-base $(( (1 << 33) + offset )) --out "$out/$set/$name" \
        > "$out/$set/$name.log" 2>&1
}

set_=${SET:-s60}
case "$set_" in
    s60) episodes=60 offset=250 ;;
    s40) episodes=40 offset=310 ;;
    *) echo "reward_swath: SET must be s60 or s40" >&2; exit 2 ;;
esac
POLICIES=uncertainty_greedy,orienteering,mcts run "$set_" "$episodes" "$offset" w0 0.0
for w in ${WIDTHS:-1.0 2.0 3.0 5.0}; do
    run "$set_" "$episodes" "$offset" "w${w%.0}" "$w"
done
