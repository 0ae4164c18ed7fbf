#!/usr/bin/env bash
# The authors' code preset with this project's MCTS (straight legs, greedy rollouts, normalised
# UCT values, the vessel's track as its marks, tree reuse, the information map) in place of the
# authors' MCTS rules, everything else the preset's: decided on 60 test scenarios of the preset's
# family beyond the first 100 (seeds 2^33 + 100 .. 159, beside the preset's own three
# uncertainty-driven policies), then run on the first 100 for the report (RESULTS.md, "The
# authors' code preset"). Usage: results/ablation/authors_preset_our_mcts.sh [OUT]
# (default /tmp/authors_our_mcts).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/authors_our_mcts}"
mkdir -p "$out"
asv=target/release/asv
dir="$out/params_our_mcts"
rm -rf "$dir"
cp -r params/authors_code "$dir"
for kv in discount=0.9 radius_scale=map_mean radius_from=uncertainty rollout=greedy \
    final_choice=most_visited visit_marks=track uct_values=normalised actions=legs \
    tree_reuse=true rebuild_on=information_map; do
    key=${kv%%=*} value=${kv#*=}
    sed -i -E "s/^( +)${key}: [^ #]+/\1${key}: ${value}/" "$dir/planner.yaml"
    grep -qE "^ +${key}: ${value}( |$)" "$dir/planner.yaml" || {
        echo "authors_preset_our_mcts: could not set ${key} in $dir/planner.yaml" >&2
        exit 1
    }
done
beyond=$(( (1 << 33) + 100 ))
"$asv" eval --params params/authors_code --models ensemble \
    --policies uncertainty_greedy,orienteering,mcts --episodes 60 --seed-base "$beyond" \
    --out "$out/preset_beyond_100"
"$asv" eval --params "$dir" --models ensemble --policies mcts --episodes 60 \
    --seed-base "$beyond" --out "$out/our_mcts_beyond_100"
"$asv" eval --params "$dir" --models ensemble --policies mcts --episodes 100 \
    --out "$out/our_mcts_first_100"
