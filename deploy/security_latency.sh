#!/usr/bin/env bash
# Latency of the node set with ROS 2 security (SROS2: Enforce, every RTPS message encrypted)
# beside without, in one sitting: RUNS pairs of `asv launch` missions (myopic + value greedy,
# BUDGET cells; the model is fast, so the figures are the DDS hops and the nodes' work),
# alternating plain and secured, on this computer only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
# Prints each run's wall time and the monitor's latencies (p50 / p99, ms) from its summary.json.
#
# Usage: deploy/security_latency.sh [BIN_DIR (default target/release)] [RUNS (3)] [BUDGET (60)]
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-target/release}
RUNS=${2:-3}
BUDGET=${3:-60}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-160} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RUST_LOG=${RUST_LOG:-error,rustdds=off,ros2_client=off}
"$BIN/asv" security create-keystore "$WORK/keystore" > /dev/null
"$BIN/asv" security create-enclave "$WORK/keystore" /asv/sensor_sim /asv/waypoint_follower \
    /asv/field_estimator /asv/planner /asv/operator > /dev/null
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores; $(date -u +%F)"
echo "run security wall_s obs->map_p50 obs->map_p99 map->wp_p50 map->wp_p99 obs->wp_p50 obs->wp_p99 decisions nrmse"
for i in $(seq 1 "$RUNS"); do
    for mode in off on; do
        out="$WORK/run_${i}_$mode"
        if [ "$mode" = on ]; then
            env ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce \
                ROS_SECURITY_KEYSTORE="$WORK/keystore" \
                "$BIN/asv" launch --model myopic --planner value_greedy --budget "$BUDGET" \
                --bin-dir "$BIN" --out "$out" > /dev/null 2>&1
        else
            "$BIN/asv" launch --model myopic --planner value_greedy --budget "$BUDGET" \
                --bin-dir "$BIN" --out "$out" > /dev/null 2>&1
        fi
        python3 - "$out/summary.json" "$i" "$mode" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
l = s["latency_ms"]
f = lambda k, q: "%.1f" % l[k][q] if l[k][q] is not None else "-"
print(sys.argv[2], sys.argv[3], "%.1f" % s["wall_s"],
      f("observation_to_map", "p50"), f("observation_to_map", "p99"),
      f("map_to_waypoint", "p50"), f("map_to_waypoint", "p99"),
      f("observation_to_waypoint", "p50"), f("observation_to_waypoint", "p99"),
      s["decisions"], "%.4f" % s["final_nrmse"])
PY
    done
done
