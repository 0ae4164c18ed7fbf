#!/usr/bin/env bash
# The ablation of RESULTS.md: each change of the fair-race work (planner signal, MCTS rebuild test,
# sensor sampling, the authors' MCTS rules) on its own on top of the settings before it, and the
# new defaults together, on 30 held-out test scenarios beyond the first 100 (seeds 2^33 + 100 ..
# 2^33 + 129), the shipped ensemble, the three uncertainty-driven policies.
# Usage: results/ablation/run.sh [OUT [NAME ...]] (default /tmp/ablation; NAMEs: only those
# variants); then results/ablation/table.py OUT.
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/ablation}"
shift || true
only=("$@")
mkdir -p "$out"
asv=target/release/asv
seed_base=$(( (1 << 33) + 100 ))

# run_eval NAME PARAMS_DIR: the ensemble and the three policies on the 30 scenarios.
run_eval() {
    if [ ${#only[@]} -gt 0 ] && [[ ! " ${only[*]} " =~ " $1 " ]]; then
        return
    fi
    if [ -e "$out/$1/summary.json" ]; then
        echo "ablation: $1 done already"
        return
    fi
    echo "ablation: $1"
    "$asv" eval --params "$2" --models ensemble --policies uncertainty_greedy,orienteering,mcts \
        --episodes 30 --seed-base "$seed_base" --out "$out/$1" > "$out/$1.log" 2>&1
}

# variant NAME [KEY=VALUE ...]: the settings before this work (the paper's epistemic variance,
# every cell touched, MCTS's rebuild test on the raw map) with each KEY (a YAML key, unique in
# its file) set to VALUE.
variant() {
    local name=$1 dir="$out/params_$1"
    shift
    rm -rf "$dir"
    cp -r params "$dir"
    for kv in uncertainty_source=epistemic_variance sampling=cells_touched \
        sensor_sampling=cells_touched rebuild_on=uncertainty "$@"; do
        local key=${kv%%=*} value=${kv#*=}
        sed -i -E "s/^( +)${key}: [^ #]+/\1${key}: ${value}/" "$dir"/*.yaml
    done
    run_eval "$name" "$dir"
}

variant before
variant signal_epistemic_std uncertainty_source=epistemic_std
variant signal_total_std uncertainty_source=total_std
variant rebuild_on_information_map rebuild_on=information_map
variant sampling_track_length sampling=track_length sensor_sampling=track_length
variant sampling_longer_axis sampling=longer_axis sensor_sampling=longer_axis
variant mcts_radius_from_information radius_from=information_map
variant mcts_random_rollouts rollout=random
variant mcts_best_mean final_choice=best_mean
variant mcts_authors_rules radius_from=information_map rollout=random final_choice=best_mean
# Everything the shipped parameter files say now, together.
run_eval defaults_together params

# Candidates for MCTS's defaults, each on top of the shipped parameter files (decided here, on
# scenarios beyond the first 100, never on the first 100).
candidate() {
    local name=$1 dir="$out/params_$1"
    shift
    rm -rf "$dir"
    cp -r params "$dir"
    for kv in "$@"; do
        local key=${kv%%=*} value=${kv#*=}
        sed -i -E "s/^( +)${key}: [^ #]+/\1${key}: ${value}/" "$dir"/*.yaml
    done
    run_eval "$name" "$dir"
}
candidate mcts_radius_absolute radius_scale=absolute

# The epistemic map's issue (16), each on top of the shipped parameter files: the first shipped
# ensemble (transposed-convolution upsampling, 2,000 maps) kept in FIRST_ENSEMBLE (a directory)
# against the shipped one, and MCTS settings tried on the shipped ensemble.
if [ -n "${FIRST_ENSEMBLE:-}" ]; then
    candidate first_ensemble "weights_dir=${FIRST_ENSEMBLE//\//\\/}"
fi
candidate mcts_radius_max_8 radius_max_cells=8.0
candidate mcts_discount_0.9 discount=0.9

# The ensemble's changes of issue 16, each on its own and together, under today's shipped
# planner settings (legs MCTS): each variable names an ensemble directory, and the variant runs
# the shipped parameter files with that ensemble. FIRST_ENSEMBLE (above) is the first shipped one
# (transposed convolution, 2,000 maps x 1 mask, 5 epochs); DATA_ONLY_ENSEMBLE the transposed
# convolution on the new data (4,000 maps x 2 masks, coverage from 0, 2 epochs); BOTH_2EPOCH_ENSEMBLE
# nearest-conv on the new data, 2 epochs (shipped 2026-12-18 .. 22); the shipped one adds a third
# epoch (`shipped`).
if [ -n "${DATA_ONLY_ENSEMBLE:-}" ]; then
    candidate ensemble_data_only "weights_dir=${DATA_ONLY_ENSEMBLE//\//\\/}"
fi
# UPSAMPLING_ONLY_ENSEMBLE: nearest-conv on the first data's recipe (2,000 maps x 1 mask, 5 epochs).
if [ -n "${UPSAMPLING_ONLY_ENSEMBLE:-}" ]; then
    candidate ensemble_upsampling_only "weights_dir=${UPSAMPLING_ONLY_ENSEMBLE//\//\\/}"
fi
if [ -n "${BOTH_2EPOCH_ENSEMBLE:-}" ]; then
    candidate ensemble_both_2_epochs "weights_dir=${BOTH_2EPOCH_ENSEMBLE//\//\\/}"
fi
# MORE_DATA_ENSEMBLE: nearest-conv on 6,000 maps x 2 masks (`--max-fields 6000`), 2 epochs: the
# candidate of 2026-12-25, as many training samples as the shipped one from 1.5x the maps.
if [ -n "${MORE_DATA_ENSEMBLE:-}" ]; then
    candidate ensemble_6000_maps "weights_dir=${MORE_DATA_ENSEMBLE//\//\\/}"
fi
# MORE_DATA_3_EPOCH_ENSEMBLE: the same members trained on to epoch 3 of a 4-epoch schedule, as the
# shipped ones were (2026-12-25, session 26): the same length as the shipped ones, from 1.5x the
# maps.
if [ -n "${MORE_DATA_3_EPOCH_ENSEMBLE:-}" ]; then
    candidate ensemble_6000_maps_3_epochs "weights_dir=${MORE_DATA_3_EPOCH_ENSEMBLE//\//\\/}"
fi
candidate shipped
