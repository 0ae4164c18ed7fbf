#!/usr/bin/env python3
"""Checks a Foxglove layout against a recorded bag, by the rules of the Foxglove app's open
source (Lichtblick, lichtblick-suite/lichtblick at 66adecb9, packages/suite-base/src/; the
same keys as Foxglove Studio's last open source), so that every panel of the layout shows
something when the bag (or a live run) is opened.

Usage: check_layout.py LAYOUT.json BAG_DIR

  * the file: `configById` and `globalVariables` objects, `playbackConfig.speed` a number, a
    `layout` tree (util/layout.ts validateLayoutData); every panel in the tree or in a Tab's
    tabs has a config and every config is placed (no orphan); panel types by the id's prefix
    (panels/index.ts); a Tab's activeTabIdx within its tabs;
  * 3D panels (panels/ThreeDeeRender): every visible topic is in the bag with a schema its
    settings apply to: a Grid (renderables/FoxgloveGrid.ts: foxglove_msgs/msg/Grid) with its
    colorField among the recorded message's fields, colorMode and colorMap among the allowed
    values and minValue < maxValue; a line (renderables/PoseArrays.ts: nav_msgs/msg/Path); a
    pose (renderables/Poses.ts: geometry_msgs/msg/PoseStamped); followTf a frame of /tf or
    /tf_static;
  * Plot paths (panels/Plot; message-path grammar `/topic.field`): the topic is in the bag and
    the field is a number in its decoded messages; timestampMethod receiveTime or headerStamp;
  * Map (panels/Map): followTopic a sensor_msgs/msg/NavSatFix topic of the bag; RosOut
    (panels/Log): topicToRender a rcl_interfaces/msg/Log topic; RawMessages: topicPath a topic.

Messages are decoded with mcap + mcap-ros2-support from the schemas stored in the file.
Prints one JSON object {"panels": {...}, "problems": [...]}; exit status 1 on any problem.
"""

import json
import numbers
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

PANEL_TYPES = {"3D", "Plot", "Tab", "map", "RosOut", "RawMessages"}
GRID = "foxglove_msgs/msg/Grid"
PATH = "nav_msgs/msg/Path"
POSE = "geometry_msgs/msg/PoseStamped"
COLOR_MODES = {"flat", "gradient", "colormap", "rgba-fields"}
COLOR_MAPS = {"turbo", "rainbow"}


def read_bag(bag_dir):
    files = sorted(Path(bag_dir).glob("*.mcap"))
    if len(files) != 1:
        raise SystemExit(f"{bag_dir}: expected one .mcap file, found {len(files)}")
    schemas, last, frames = {}, {}, set()
    with open(files[0], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, msg in reader.iter_decoded_messages():
            schemas[channel.topic] = schema.name
            last[channel.topic] = msg
            if channel.topic in ("/tf", "/tf_static"):
                for t in msg.transforms:
                    frames.update([t.header.frame_id, t.child_frame_id])
    return schemas, last, frames


def field_value(msg, path):
    for part in path.split("."):
        msg = getattr(msg, part)
    return msg


def placed(node, out):
    """Panel ids of a mosaic tree (a string or {first, second, ...})."""
    if isinstance(node, str):
        out.append(node)
    elif isinstance(node, dict):
        placed(node.get("first"), out)
        placed(node.get("second"), out)
    elif node is not None:
        raise ValueError(f"not a layout node: {node!r}")
    return out


def main():
    layout = json.loads(Path(sys.argv[1]).read_text())
    schemas, last, frames = read_bag(sys.argv[2])
    problems, panels = [], {}

    def need(ok, what):
        if not ok:
            problems.append(what)
        return ok

    config = layout.get("configById")
    need(isinstance(config, dict), "configById is not an object")
    need(isinstance(layout.get("globalVariables"), dict), "globalVariables is not an object")
    need(isinstance(layout.get("playbackConfig", {}).get("speed"), numbers.Number),
         "playbackConfig.speed is not a number")
    ids = placed(layout.get("layout"), [])
    for pid, cfg in config.items():
        if pid.split("!")[0] == "Tab":
            tabs = cfg.get("tabs", [])
            need(isinstance(tabs, list) and 0 <= cfg.get("activeTabIdx", 0) < len(tabs),
                 f"{pid}: activeTabIdx outside its tabs")
            for tab in tabs:
                ids = placed(tab.get("layout"), ids)
    for pid in ids:
        need(pid in config, f"panel {pid} is placed but has no config")
    for pid in config:
        need(pid in ids, f"panel {pid} has a config but is placed nowhere")

    for pid, cfg in config.items():
        kind = pid.split("!")[0]
        if not need(kind in PANEL_TYPES, f"{pid}: unknown panel type {kind}"):
            continue
        shown = []
        if kind == "3D":
            need(cfg.get("followTf") in frames, f"{pid}: followTf {cfg.get('followTf')} not in /tf")
            for topic, s in cfg.get("topics", {}).items():
                if not s.get("visible"):
                    continue
                schema = schemas.get(topic)
                if not need(schema is not None, f"{pid}: topic {topic} is not in the bag"):
                    continue
                if "colorField" in s:
                    need(schema == GRID, f"{pid}: {topic} has grid settings but is a {schema}")
                    fields = [f.name for f in last[topic].fields]
                    need(s["colorField"] in fields,
                         f"{pid}: {topic} has no field {s['colorField']} (fields {fields})")
                    need(s.get("colorMode") in COLOR_MODES, f"{pid}: colorMode {s.get('colorMode')}")
                    need(s.get("colorMap", "turbo") in COLOR_MAPS, f"{pid}: colorMap {s.get('colorMap')}")
                    need(s.get("minValue", 0) < s.get("maxValue", 1), f"{pid}: {topic} range")
                elif s.get("type") == "line":
                    need(schema == PATH, f"{pid}: {topic} drawn as a line but is a {schema}")
                else:
                    need(schema == POSE, f"{pid}: {topic} drawn as a pose but is a {schema}")
                shown.append(topic)
        elif kind == "Plot":
            for p in cfg.get("paths", []):
                topic, _, field = p["value"].partition(".")
                need(p.get("timestampMethod") in ("receiveTime", "headerStamp"),
                     f"{pid}: {p['value']} timestampMethod {p.get('timestampMethod')}")
                if not need(topic in last, f"{pid}: topic {topic} is not in the bag"):
                    continue
                try:
                    value = field_value(last[topic], field)
                except AttributeError:
                    value = None
                need(isinstance(value, numbers.Number) and not isinstance(value, bool),
                     f"{pid}: {p['value']} is not a number in the bag ({value!r})")
                shown.append(p["value"])
        elif kind == "map":
            topic = cfg.get("followTopic")
            need(schemas.get(topic) == "sensor_msgs/msg/NavSatFix",
                 f"{pid}: followTopic {topic} is not a NavSatFix topic of the bag")
            shown.append(topic)
        elif kind == "RosOut":
            topic = cfg.get("topicToRender", "/rosout")
            need(schemas.get(topic) == "rcl_interfaces/msg/Log", f"{pid}: {topic} is not a log")
            shown.append(topic)
        elif kind == "RawMessages":
            topic = cfg.get("topicPath", "").partition(".")[0]
            need(topic in schemas, f"{pid}: {topic} is not in the bag")
            shown.append(topic)
        panels[pid] = shown
    print(json.dumps({"panels": panels, "problems": problems}))
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
