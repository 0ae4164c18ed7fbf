"""Independent readers of a recorded bag (what our users open it with).

Usage: check_bag.py BAG_DIR

  * mcap + mcap-ros2-support: reads BAG_DIR/*.mcap through its summary (the index must be
    complete) and decodes every message with the schema text stored in the file;
  * rosbags AnyReader: opens the bag directory (metadata.yaml) and, separately, the bare .mcap
    file, and decodes every message with its own type store (our custom types registered from
    our .msg files).

Prints one JSON object: message counts per topic for each reader, the observations
[sequence, x, y, value], the waypoints [x, y], the decision steps of the statuses, and the
metadata records. Exit status 1 if any reader fails or the readers disagree on a count or a value.
"""

import json
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

ROOT = Path(__file__).resolve().parents[2]
CUSTOM = {
    "grid_map_msgs/msg/GridMapInfo": ROOT / "msgs/interfaces/grid_map_msgs/msg/GridMapInfo.msg",
    "grid_map_msgs/msg/GridMap": ROOT / "msgs/interfaces/grid_map_msgs/msg/GridMap.msg",
    "asv_msgs/msg/Observation": ROOT / "msgs/msg/Observation.msg",
    "asv_msgs/msg/MissionStatus": ROOT / "msgs/msg/MissionStatus.msg",
    "asv_msgs/msg/MapInfo": ROOT / "msgs/msg/MapInfo.msg",
}


def extract(topic, msg, out):
    """The values the test compares, from a decoded message of either reader."""
    if topic.endswith("/observations"):
        out["observations"].append(
            [int(msg.sequence), float(msg.position.x), float(msg.position.y), float(msg.value)]
        )
    elif topic.endswith("/waypoint"):
        out["waypoints"].append([float(msg.pose.position.x), float(msg.pose.position.y)])
    elif topic.endswith("/status"):
        out["steps"].append(int(msg.step))


def empty():
    return {"counts": {}, "observations": [], "waypoints": [], "steps": []}


def read_mcap(path):
    out = empty()
    metadata = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        if summary is None:
            raise SystemExit(f"mcap: {path} has no summary")
        for _schema, channel, _message, decoded in reader.iter_decoded_messages():
            out["counts"][channel.topic] = out["counts"].get(channel.topic, 0) + 1
            extract(channel.topic, decoded, out)
        for record in reader.iter_metadata():
            metadata[record.name] = dict(record.metadata)
    return out, metadata


def read_rosbags(path, store):
    out = empty()
    with AnyReader([path], default_typestore=store) as reader:
        for connection, _t, raw in reader.messages(connections=reader.connections):
            msg = reader.deserialize(raw, connection.msgtype)
            out["counts"][connection.topic] = out["counts"].get(connection.topic, 0) + 1
            extract(connection.topic, msg, out)
    return out


def main():
    bag = Path(sys.argv[1])
    files = sorted(bag.glob("*.mcap"))
    if len(files) != 1:
        raise SystemExit(f"{bag}: expected one .mcap file, found {len(files)}")
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    for name, path in CUSTOM.items():
        types.update(get_types_from_msg(path.read_text(), name))
    store.register(types)

    via_mcap, metadata = read_mcap(files[0])
    via_dir = read_rosbags(bag, store)
    via_file = read_rosbags(files[0], store)
    problems = []
    for name, other in [("rosbags (directory)", via_dir), ("rosbags (bare .mcap)", via_file)]:
        for key in ["counts", "observations", "waypoints", "steps"]:
            if other[key] != via_mcap[key]:
                problems.append(f"{name} and mcap-ros2-support disagree on {key}")
    print(json.dumps({"mcap_ros2": via_mcap, "rosbags_dir_counts": via_dir["counts"],
                      "rosbags_file_counts": via_file["counts"], "metadata": metadata,
                      "problems": problems}))
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
