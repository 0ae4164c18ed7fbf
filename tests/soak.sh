#!/usr/bin/env bash
# Soak: many short launches back to back, then one long mission, inside a private network
# namespace (nothing leaves this computer). Checks that the launches leave no process, socket or
# shared-memory segment behind, that every node's resident memory stays flat (within 10 %) after
# its warm-up on the long mission, and that the launcher's (recorder and monitor, whose caches
# fill first) holds over the mission's last quarter (asv launch samples it every second:
# resources.csv, resources.png, summary.json "memory"). Needs root (unshare -n) and the release
# build.
#   tests/soak.sh [LAUNCHES (20)] [LONG_BUDGET_CELLS (3000)] [OUT (/tmp/asv_soak)]
set -euo pipefail
cd "$(dirname "$0")/.."
launches=${1:-20}
budget=${2:-3000}
out=${3:-/tmp/asv_soak}
if [[ "${ASV_SOAK_INSIDE:-}" != 1 ]]; then
    [[ -e "$out" ]] && { echo "tests/soak.sh: $out exists; give another OUT or remove it" >&2; exit 1; }
    cargo build --release --workspace --bins >&2
    exec env ASV_SOAK_INSIDE=1 unshare -n "$0" "$launches" "$budget" "$out"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
export ROS_DOMAIN_ID=7 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST RUST_LOG=warn,rustdds=off,ros2_client=error
asv=target/release/asv
mkdir -p "$out"
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); commit $(git rev-parse --short HEAD); $(date -u +%F)"

# What is left over: node processes of this soak, sockets in this namespace, /dev/shm entries.
left() {
    local procs sockets shm
    procs=$(pgrep -fc "$out/" || true)
    sockets=$(ss -uatn | tail -n +2 | wc -l)
    shm=$(find /dev/shm -mindepth 1 -maxdepth 1 | wc -l)
    echo "$procs $sockets $shm"
}
shm_before=$(find /dev/shm -mindepth 1 -maxdepth 1 | wc -l)
echo "before: processes, sockets, shared-memory entries: $(left)"
fails=0
start=$(date +%s)
for i in $(seq 1 "$launches"); do
    $asv launch --model myopic --planner value_greedy --budget 10 --seed "$i" --out "$out/short_$i" \
        >"$out/short_$i.log" 2>&1 || { echo "launch $i failed: $(tail -2 "$out/short_$i.log")"; fails=$((fails + 1)); }
    read -r procs sockets shm <<<"$(left)"
    if [[ $procs != 0 || $sockets != 0 || $shm != "$shm_before" ]]; then
        echo "after launch $i: $procs processes, $sockets sockets, $shm shared-memory entries left"
        fails=$((fails + 1))
    fi
done
echo "$launches short launches in $(($(date +%s) - start)) s; after them: processes, sockets, shared-memory entries: $(left)"

echo "one long mission: myopic + uncertainty greedy, budget $budget cells"
/usr/bin/time -f "%e s wall, launcher peak RSS %M kB" \
    $asv launch --model myopic --planner uncertainty_greedy --budget "$budget" --timeout-s 7200 --out "$out/long" 2>&1 | tail -2
python3 - "$out/long/summary.json" "$out/long/resources.csv" <<'PY' || fails=$((fails + 1))
import csv, json, sys
s = json.load(open(sys.argv[1]))
print(f"{s['decisions']} decisions, {s['distance_cells']:.0f} cells, {s['wall_s']:.0f} s")
# The launcher's samples over the run (asv launch samples every process every second).
launcher = [float(r["resident_mib"]) for r in csv.DictReader(open(sys.argv[2]))
            if r["process"] == "asv_launch"]
print("| process | samples | first MiB | after warm-up MiB | peak after it MiB | final MiB | growth |")
print("|---|---|---|---|---|---|---|")
worst = 0.0
for m in s["memory"]:
    g = m["peak_after_warm_mib"] / m["warm_mib"] - 1
    if m["process"] != "asv_launch":
        worst = max(worst, g)
    print(f"| {m['process']} | {m['samples']} | {m['first_mib']:.1f} | {m['warm_mib']:.1f} | {m['peak_after_warm_mib']:.1f} | {m['final_mib']:.1f} | {100 * g:+.1f} % |")
print(f"largest growth of a node after the warm-up: {100 * worst:.1f} % (flat: within 10 %)")
# The launcher is not a node: its recorder's and monitor's caches fill over the first decisions
# (64 maps, 1,000 readings), then it must hold: over the last quarter of the run, within 2 %.
tail = launcher[len(launcher) * 3 // 4:]
held = bool(tail) and max(tail) / tail[0] - 1 <= 0.02
print(f"launcher over the last quarter: {tail[0]:.1f} -> max {max(tail):.1f} MiB "
      f"({'holds' if held else 'still grows'}: within 2 %)" if tail else "no launcher samples")
sys.exit(0 if worst <= 0.10 and s["memory"] and held else 1)
PY
echo "after the long mission: processes, sockets, shared-memory entries: $(left)"
echo "resources.png and resources.csv in $out/long"
[[ $fails == 0 ]] && echo "soak passed" || { echo "soak FAILED ($fails)"; exit 1; }
