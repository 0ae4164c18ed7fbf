#!/usr/bin/env bash
# Regenerates bags/fixture_short/, the committed test fixture: a short mission (myopic + value
# greedy, 20 cells of path, the first held-out test scenario) recorded by `asv launch` on this
# computer only. The tests replay and re-evaluate it.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --workspace --bins
rm -rf bags/fixture_short
ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-77}" ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
    target/release/asv launch --model myopic --planner value_greedy --budget 20 --out bags/fixture_short
# Logs and the planner's checkpoint are not part of the fixture.
rm -rf bags/fixture_short/logs bags/fixture_short/planner_state.json
du -sh bags/fixture_short
