#!/usr/bin/env bash
# Fuzzes the bag reader, the CDR decoders and each node's decode of its DDS inputs for SECONDS
# each (default 180; TARGET... to run only those), growing the corpora in fuzz/corpus/
# (committed; the test suite replays them). Needs `cargo install cargo-fuzz` and the nightly
# toolchain.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-180}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(bag_reader cdr_decoders sensor_sim_inputs field_estimator_inputs planner_inputs waypoint_follower_inputs launch_monitor_inputs)
fi
for target in "${targets[@]}"; do mkdir -p "corpus/$target"; done
# Seeds: the committed fixture bag, a cut copy of it, and CDR of the shipped samples.
if [ -z "$(ls -A corpus/bag_reader)" ]; then
    cp ../bags/fixture_short/fixture_short.mcap corpus/bag_reader/fixture.mcap
    head -c 4096 ../bags/fixture_short/fixture_short.mcap > corpus/bag_reader/cut_4k.mcap
fi
# The node-input targets: real samples of that bag, framed as fuzz/src/node_inputs.rs reads them.
for target in "${targets[@]}"; do
    if [[ "$target" == *_inputs && -z "$(ls -A "corpus/$target")" ]]; then
        ../.venv/bin/python seed_inputs.py ../bags/fixture_short/fixture_short.mcap corpus "$target"
    fi
done
for target in "${targets[@]}"; do
    cargo +nightly fuzz run --sanitizer none "$target" "corpus/$target" -- \
        -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=4096
done
# Keep the corpora small: only inputs that add coverage. (Inputs that once crashed a target go
# to fuzz/regressions/, which cmin does not touch.)
for target in "${targets[@]}"; do
    cargo +nightly fuzz cmin --sanitizer none "$target" "corpus/$target" -- -max_len=65536 >/dev/null 2>&1 || true
done
