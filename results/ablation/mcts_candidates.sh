#!/usr/bin/env bash
# MCTS candidates of issue 14 (session of 2026-12-21), each on top of the shipped parameter files,
# decided on 60 test scenarios beyond the first 100 and beyond the 30 of run.sh (seeds 2^33 + 130
# .. 2^33 + 189), the shipped ensemble, uncertainty greedy and MCTS.
# Usage: results/ablation/mcts_candidates.sh [OUT [NAME ...]]; then results/ablation/table.py OUT.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/mcts_candidates}"
shift || true
only=("$@")
mkdir -p "$out"
asv=target/release/asv
seed_base=$(( (1 << 33) + 130 ))

# candidate NAME [KEY=VALUE ...]: the shipped parameter files with each KEY (a YAML key, unique in
# its file) set to VALUE.
candidate() {
    local name=$1 dir="$out/params_$1"
    shift
    if [ ${#only[@]} -gt 0 ] && [[ ! " ${only[*]} " =~ " $name " ]]; then
        return
    fi
    if [ -e "$out/$name/summary.json" ]; then
        echo "candidates: $name done already"
        return
    fi
    rm -rf "$dir"
    cp -r params "$dir"
    for kv in "$@"; do
        local key=${kv%%=*} value=${kv#*=}
        grep -qE "^ +${key}: " "$dir"/*.yaml || { echo "no key $key" >&2; exit 1; }
        sed -i -E "s/^( +)${key}: [^ #]+/\1${key}: ${value}/" "$dir"/*.yaml
    done
    echo "candidates: $name"
    "$asv" eval --params "$dir" --models ensemble --policies uncertainty_greedy,mcts \
        --episodes 60 --seed-base "$seed_base" --out "$out/$name" > "$out/$name.log" 2>&1
}

candidate shipped
candidate visit_swath visit_marks=swath
candidate discount_0.95 discount=0.95
candidate actuation_5 actuation_cells=5.0
candidate exploration_0.5 exploration_c=0.5
