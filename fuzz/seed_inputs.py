#!/usr/bin/env python3
"""Seeds the node-input fuzz corpora (fuzz/corpus/<node>_inputs/) with the real samples of the
committed fixture bag, framed as fuzz/src/node_inputs.rs reads them: the byte that picks the
topic, then the sample's CDR (for field_estimator's observations, several samples, each after a
byte giving its length). Reads the bag with the mcap package (tests/peers/requirements.txt)."""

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
}
PER_TOPIC = 3


def main(bag, corpus):
    samples = {}
    with open(bag, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            kept = samples.setdefault(channel.topic, [])
            if len(kept) < 20:
                kept.append(message.data)
    for target, picks in PICKS.items():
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
