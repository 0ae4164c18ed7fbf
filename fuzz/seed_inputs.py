#!/usr/bin/env python3
"""Seeds the node-input fuzz corpora (fuzz/corpus/<node>_inputs/) with the real samples of the
committed fixture bag, framed as fuzz/src/node_inputs.rs reads them: the byte that picks the
topic, then the sample's CDR (for field_estimator's observations, several samples, each after a
byte giving its length; for the launch's monitor, a run of samples in the bag's order, each after
its pick byte and two bytes of length). Reads the bag with the mcap package
(tests/peers/requirements.txt). Arguments: BAG CORPUS [TARGET...] (default: every target)."""

import pathlib
import sys

from mcap.reader import make_reader

# node -> {topic: pick byte}, in node_inputs.rs's order.
PICKS = {
    "sensor_sim_inputs": {"/asv/odom": 0, "/asv/waypoint": 1},
    "field_estimator_inputs": {"/asv/observations": 0, "/asv/ground_truth": 1, "/clock": 2},
    "planner_inputs": {"/asv/map": 0, "/asv/map_info": 1, "/asv/odom": 2, "/asv/arrival": 3,
                       "/asv/navigation_map": 4},
    "waypoint_follower_inputs": {"/asv/waypoint": 0, "/clock": 1},
    "launch_monitor_inputs": {"/asv/ground_truth": 0, "/asv/observations": 1, "/asv/map": 2,
                              "/asv/map_info": 3, "/asv/waypoint": 4, "/asv/status": 5},
}
# The monitor's seeds: runs of this many samples, each short enough for the fuzzer's inputs.
MONITOR_RUN = 200
MONITOR_MAX = 60000
PER_TOPIC = 3


def monitor_seed(run, picks):
    """A run of (topic, CDR) as the monitor target reads it."""
    return b"".join(bytes([picks[topic]]) + len(data).to_bytes(2, "little") + data
                    for topic, data in run)


def main(bag, corpus, *targets):
    samples = {}
    monitor = PICKS["launch_monitor_inputs"]
    run = []
    with open(bag, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            kept = samples.setdefault(channel.topic, [])
            if len(kept) < 20:
                kept.append(message.data)
            if (channel.topic in monitor and len(message.data) < MONITOR_MAX
                    and len(run) < MONITOR_RUN):
                run.append((channel.topic, message.data))
    for target, picks in PICKS.items():
        if targets and target not in targets:
            continue
        if target == "launch_monitor_inputs":
            out = pathlib.Path(corpus) / target
            out.mkdir(parents=True, exist_ok=True)
            (out / "seed_mission").write_bytes(monitor_seed(run, picks))
            for topic in picks:
                # (The maps of the fixture are longer than an input: a ground truth, which is a
                # GridMap too, stands in for one.)
                source = "/asv/ground_truth" if topic == "/asv/map" else topic
                one = [(topic, d) for t, d in run if t == source][:PER_TOPIC]
                name = topic.strip("/").replace("/", "_")
                (out / f"seed_{name}").write_bytes(monitor_seed(one, picks))
            continue
        out = pathlib.Path(corpus) / target
        out.mkdir(parents=True, exist_ok=True)
        for topic, pick in picks.items():
            found = samples.get(topic, [])
            if topic == "/asv/observations" and found:
                framed = b"".join(bytes([len(d)]) + d for d in found if len(d) < 256)
                (out / "seed_observations").write_bytes(bytes([pick]) + framed)
                continue
            for i, data in enumerate(found[:PER_TOPIC]):
                name = topic.strip("/").replace("/", "_")
                (out / f"seed_{name}_{i}").write_bytes(bytes([pick]) + data)
    return 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
