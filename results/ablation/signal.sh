#!/usr/bin/env bash
# The planners' signal (`uncertainty_source`) again, with the six-epoch ensemble: the shipped
# total std sqrt(epistemic + aleatoric) against the epistemic std and the paper's epistemic
# variance, for uncertainty greedy, orienteering and MCTS (the search first on, as shipped). The
# choice of 2026-12-17 (RESULTS.md, the ablation) was made with the ensemble whose epistemic map
# showed its upsampling's grid; this one shows none. On fresh test scenarios beyond every set used
# before: 2^33 + 410 .. 509 to decide, 2^33 + 510 .. 609 to confirm. RESULTS.md, "The planners'
# signal with the six-epoch ensemble". Usage: results/ablation/signal.sh [OUT [WEIGHTS_DIR]]
# (default /tmp/signal, models/ensemble; SET=decide or confirm), then
# results/ablation/paired.py OUT/decide total_std uncertainty_greedy,orienteering,mcts (each
# policy alone too).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/signal}"
weights="${2:-models/ensemble}"
asv=target/release/asv
mkdir -p "$out"

# run SET EPISODES SEED_OFFSET SOURCE
run() {
    local set=$1 episodes=$2 offset=$3 source=$4 dir="$out/params_$4"
    [ -e "$out/$set/$source/summary.json" ] && return
    rm -rf "$dir"
    cp -r params "$dir"
    sed -i -E "s|^( +)weights_dir: [^ #]+|\1weights_dir: ${weights}|" "$dir/field_estimator.yaml"
    sed -i -E "s/^( +)uncertainty_source: [^ #]+/\1uncertainty_source: ${source}/" "$dir/planner.yaml"
    grep -qE "^ +uncertainty_source: ${source}( |$)" "$dir/planner.yaml" || {
        echo "signal: could not set uncertainty_source in $dir/planner.yaml" >&2
        exit 1
    }
    mkdir -p "$out/$set"
    echo "signal: $set $source"
    "$asv" eval --params "$dir" --models ensemble \
        --policies uncertainty_greedy,orienteering,mcts --episodes "$episodes" \
        --seed-base $(( (1 << 33) + offset )) --out "$out/$set/$source" > "$out/$set/$source.log" 2>&1
}

case "${SET:-decide}" in
    decide) offset=410 ;;
    confirm) offset=510 ;;
    *) echo "signal: SET must be decide or confirm" >&2; exit 2 ;;
esac
for source in total_std epistemic_std epistemic_variance; do
    run "${SET:-decide}" 100 "$offset" "$source"
done
