#!/usr/bin/env bash
# Fuzzes the bag reader and the CDR decoders for SECONDS each (default 180), growing the corpora
# in fuzz/corpus/ (committed; the test suite replays them). Needs `cargo install cargo-fuzz` and
# the nightly toolchain.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-180}"
mkdir -p corpus/bag_reader corpus/cdr_decoders
# Seeds: the committed fixture bag, a cut copy of it, and CDR of the shipped samples.
if [ -z "$(ls -A corpus/bag_reader)" ]; then
    cp ../bags/fixture_short/fixture_short.mcap corpus/bag_reader/fixture.mcap
    head -c 4096 ../bags/fixture_short/fixture_short.mcap > corpus/bag_reader/cut_4k.mcap
fi
for target in bag_reader cdr_decoders; do
    cargo +nightly fuzz run --sanitizer none "$target" "corpus/$target" -- \
        -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=4096
done
# Keep the corpora small: only inputs that add coverage. (Inputs that once crashed a target go
# to fuzz/regressions/, which cmin does not touch.)
for target in bag_reader cdr_decoders; do
    cargo +nightly fuzz cmin --sanitizer none "$target" "corpus/$target" -- -max_len=65536 >/dev/null 2>&1 || true
done
