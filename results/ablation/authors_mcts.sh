#!/usr/bin/env bash
# The authors' MCTS rules added to params/authors_code on 2026-12-25 (their simulated sensor's
# disc, their linear radius rule, UCT on raw values, a fresh tree at every call), each on its own
# on top of the preset before them and all together (the preset now), in the authors' preset with
# its shipped ensemble, on 30 held-out test scenarios beyond the first 100 (seeds 2^33 + 100 ..
# 2^33 + 129), uncertainty greedy beside them as the reference.
# Usage: results/ablation/authors_mcts.sh [OUT [NAME ...]]; then results/ablation/table.py OUT.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/ablation_authors_mcts}"
shift || true
only=("$@")
mkdir -p "$out"
asv=target/release/asv
seed_base=$(( (1 << 33) + 100 ))

# variant NAME POLICIES [KEY=VALUE ...]: the preset before 2026-12-25 with each KEY (a YAML key,
# unique in its file) set to VALUE.
variant() {
    local name=$1 policies=$2 dir="$out/params_$1"
    shift 2
    if [ ${#only[@]} -gt 0 ] && [[ ! " ${only[*]} " =~ " $name " ]]; then
        return
    fi
    if [ -e "$out/$name/summary.json" ]; then
        echo "ablation: $name done already"
        return
    fi
    rm -rf "$dir"
    cp -r params/authors_code "$dir"
    for kv in "$@"; do
        local key=${kv%%=*} value=${kv#*=}
        sed -i -E "s/^( +)${key}: [^ #]+/\1${key}: ${value}/" "$dir"/*.yaml
    done
    echo "ablation: $name"
    "$asv" eval --params "$dir" --models ensemble --policies "$policies" \
        --episodes 30 --seed-base "$seed_base" --out "$out/$name" > "$out/$name.log" 2>&1
}

before=(radius_scale=map_mean visit_marks=track uct_values=normalised tree_reuse=true
    rebuild_on=information_map)
variant before uncertainty_greedy,mcts "${before[@]}"
variant disc uncertainty_greedy,mcts "${before[@]}" visit_marks=disc
variant linear_radius uncertainty_greedy,mcts "${before[@]}" radius_scale=linear
variant raw_uct uncertainty_greedy,mcts "${before[@]}" uct_values=raw
variant fresh_tree uncertainty_greedy,mcts "${before[@]}" tree_reuse=false rebuild_on=uncertainty
variant together uncertainty_greedy,mcts
