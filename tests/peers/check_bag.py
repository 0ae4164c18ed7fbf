"""Independent readers of a recorded bag (what our users open it with).

Usage: check_bag.py BAG_DIR [LAT LON ALT]

  * mcap + mcap-ros2-support: reads BAG_DIR/*.mcap through its summary (the index must be
    complete) and decodes every message with the schema text stored in the file;
  * rosbags AnyReader: opens the bag directory (metadata.yaml) and, separately, the bare .mcap
    file, and decodes every message with its own type store (our custom types registered from
    our .msg files).

Prints one JSON object: message counts per topic for each reader, the observations
[sequence, x, y, value], the waypoints [x, y], the decision steps of the statuses, the map
metrics [observations, rmse, nrmse, iou], and the
metadata records; the /rosout records per logger and level ("asv.planner 20"; none may come
from the DDS libraries, rustdds and ros2_client); whether the
transform tree chains base_link to map at every odometry stamp;
and, for the last map and the last ground truth, how their foxglove_msgs/Grid
form agrees with the grid_map_msgs/GridMap one (read by grid_map's conventions: data column-major
from the map's +x, +y corner; a Grid row-major from its corner `pose`), cell by cell and in place.
With the map origin (LAT LON ALT, WGS84), also how far each satellite fix lies from the odometry
of the same stamp, and each geographic waypoint from its waypoint, through PROJ's own conversion
(pyproj: geodetic -> ECEF -> the topocentric frame at the origin), in metres.
Exit status 1 if any reader fails, the readers disagree on a count or a value, or a Grid differs
from its GridMap.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np
from pyproj import Transformer

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

ROOT = Path(__file__).resolve().parents[2]
CUSTOM = {
    "grid_map_msgs/msg/GridMapInfo": ROOT / "msgs/interfaces/grid_map_msgs/msg/GridMapInfo.msg",
    "grid_map_msgs/msg/GridMap": ROOT / "msgs/interfaces/grid_map_msgs/msg/GridMap.msg",
    "foxglove_msgs/msg/Vector2": ROOT / "msgs/interfaces/foxglove_msgs/msg/Vector2.msg",
    "foxglove_msgs/msg/PackedElementField": ROOT
    / "msgs/interfaces/foxglove_msgs/msg/PackedElementField.msg",
    "foxglove_msgs/msg/Grid": ROOT / "msgs/interfaces/foxglove_msgs/msg/Grid.msg",
    "geographic_msgs/msg/GeoPoint": ROOT / "msgs/interfaces/geographic_msgs/msg/GeoPoint.msg",
    "geographic_msgs/msg/GeoPose": ROOT / "msgs/interfaces/geographic_msgs/msg/GeoPose.msg",
    "geographic_msgs/msg/GeoPoseStamped": ROOT
    / "msgs/interfaces/geographic_msgs/msg/GeoPoseStamped.msg",
    "asv_msgs/msg/Observation": ROOT / "msgs/msg/Observation.msg",
    "asv_msgs/msg/MissionStatus": ROOT / "msgs/msg/MissionStatus.msg",
    "asv_msgs/msg/MapInfo": ROOT / "msgs/msg/MapInfo.msg",
    "asv_msgs/msg/MapMetrics": ROOT / "msgs/msg/MapMetrics.msg",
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
    elif topic.endswith("/odom"):
        p = msg.pose.pose.position
        out["odom"].append(((int(msg.header.stamp.sec), int(msg.header.stamp.nanosec)),
                            msg.header.frame_id, msg.child_frame_id, float(p.x), float(p.y)))
    elif topic.endswith("/fix"):
        out["fix"].append(((int(msg.header.stamp.sec), int(msg.header.stamp.nanosec)),
                           float(msg.latitude), float(msg.longitude), float(msg.altitude),
                           int(msg.status.status), list(map(float, msg.position_covariance))))
    elif topic.endswith("/waypoint_geo"):
        p = msg.pose.position
        out["waypoint_geo"].append([float(p.latitude), float(p.longitude), float(p.altitude)])
    elif topic.endswith("/map_metrics"):
        out["metrics"].append([int(msg.observation_count), float(msg.rmse), float(msg.nrmse),
                               float(msg.iou)])
    elif topic == "/rosout":
        key = f"{msg.name} {int(msg.level)}"
        out["rosout"][key] = out["rosout"].get(key, 0) + 1
        # The DDS libraries' own records stay off DDS (publishing one logs another).
        if msg.function.startswith(("rustdds", "ros2_client")) or "rustdds::" in msg.msg:
            out["rosout_dds"] += 1
    elif topic in ("/tf", "/tf_static"):
        for t in msg.transforms:
            out[topic[1:]].append(((int(t.header.stamp.sec), int(t.header.stamp.nanosec)),
                                   t.header.frame_id, t.child_frame_id,
                                   float(t.transform.translation.x), float(t.transform.translation.y)))
    elif topic.rsplit("/", 1)[-1] in ("map", "map_grid", "ground_truth", "ground_truth_grid"):
        # The last few of each by stamp: a map and its Grid share one, and a bag cut short (a
        # killed recorder) may end between the two.
        name = topic.rsplit("/", 1)[-1]
        header = msg.timestamp if name.endswith("_grid") else msg.header.stamp
        kept = out["last"].setdefault(name, {})
        kept[(int(header.sec), int(header.nanosec))] = msg
        if len(kept) > LAST_KEPT:
            del kept[min(kept)]


def grid_map_layers(m):
    """{layer: [y][x] array} of a GridMap, and the map's outer corner (x, y)."""
    resolution, length = float(m.info.resolution), float(m.info.length_x)
    if not (math.isfinite(resolution) and resolution > 0 and math.isfinite(length)):
        raise SystemExit(f"GridMap: resolution {resolution}, length_x {length}")
    n = int(round(length / resolution))
    layers = {}
    for name, array in zip(m.layers, m.data):
        dims = [(d.label, int(d.size), int(d.stride)) for d in array.layout.dim]
        if dims != [("column_index", n, n * n), ("row_index", n, n)]:
            raise SystemExit(f"GridMap layer {name}: layout {dims}")
        # data[j * n + i]: index (i, j) of grid_map, i from +x down, j from +y down.
        by_j_i = np.asarray(array.data, dtype=np.float32).reshape(n, n)
        layers[name] = by_j_i[::-1, ::-1]
    corner = (m.info.pose.position.x - m.info.length_x / 2, m.info.pose.position.y - m.info.length_y / 2)
    return layers, corner, float(m.info.resolution)


def grid_fields(g):
    """{field: [row][column] array} of a foxglove Grid of float32 fields."""
    data = np.frombuffer(bytes(bytearray(g.data)), dtype=np.uint8)
    rows = len(data) // int(g.row_stride)
    out = {}
    for f in g.fields:
        if int(f.type) != 7:
            raise SystemExit(f"Grid field {f.name}: type {f.type}, not FLOAT32")
        cells = np.empty((rows, int(g.column_count)), dtype=np.float32)
        for r in range(rows):
            for c in range(int(g.column_count)):
                o = r * int(g.row_stride) + c * int(g.cell_stride) + int(f.offset)
                cells[r, c] = data[o : o + 4].view("<f4")[0]
        out[f.name] = cells
    return out


# Maps (and Grids) kept by stamp to pair the latest of each kind that the bag has both of.
LAST_KEPT = 8


def compare_grids(last):
    """For (map, map_grid) and (ground_truth, ground_truth_grid), the latest stamp the bag holds
    both of: the fields, the largest cell difference against the GridMap's layer, and whether
    cell size and corner agree."""
    report = {}
    for map_topic, grid_topic in [("map", "map_grid"), ("ground_truth", "ground_truth_grid")]:
        both = set(last.get(map_topic, {})) & set(last.get(grid_topic, {}))
        if not both:
            continue
        stamp = max(both)
        m = last[map_topic][stamp]
        layers, corner, resolution = grid_map_layers(m)
        g = last[grid_topic][stamp]
        fields = grid_fields(g)
        diff = max(float(np.max(np.abs(fields[f] - layers[f]))) for f in fields)
        report[grid_topic] = {
            "fields": [f.name for f in g.fields],
            "shape": list(next(iter(fields.values())).shape),
            "max_abs_difference": diff,
            "same_place": bool(
                abs(g.pose.position.x - corner[0]) < 1e-9
                and abs(g.pose.position.y - corner[1]) < 1e-9
                and g.cell_size.x == resolution
                and g.cell_size.y == resolution
                and g.frame_id == m.header.frame_id
            ),
        }
    return report


def check_tf(out):
    """Whether base_link chains to map at every odometry stamp: the static transforms (parent,
    child, translation), and how many odometry messages have a /tf transform from their frame to
    their child frame at their stamp, at their position."""
    moving = {(stamp, parent, child): (x, y) for stamp, parent, child, x, y in out.pop("tf")}
    static = [[parent, child, x, y] for _s, parent, child, x, y in out.pop("tf_static")]
    static_children = {child: parent for parent, child, _x, _y in static}
    odometry = out.pop("odom")
    chained, unchained = 0, []
    for stamp, frame, child, x, y in odometry:
        at = moving.get((stamp, frame, child))
        if at is not None and at == (x, y) and static_children.get(frame) == "map":
            chained += 1
        else:
            unchained.append(list(stamp))
    # The vessel's largest move between two odometry messages in their recorded order (a vessel
    # restarted at its start cell jumps).
    jump = max((((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5
                for (_s0, _f0, _c0, x0, y0), (_s1, _f1, _c1, x1, y1) in zip(odometry, odometry[1:])),
               default=0.0)
    return {"static": static, "odometry": len(odometry), "chained_to_map": chained,
            "unchained_stamps": unchained, "largest_jump_m": jump,
            "last_odometry_stamp": list(max(s for s, *_ in odometry)) if odometry else None,
            "odometry_frames": sorted({f"{f}->{c}" for _s, f, c, _x, _y in odometry})}


def check_geo(out, origin):
    """Distances [m] between the geographic and the local forms, through PROJ."""
    fixes, geo_waypoints = out.pop("fix"), out.pop("waypoint_geo")
    if origin is None:
        return None
    lat0, lon0, h0 = origin
    to_local = Transformer.from_pipeline(
        "+proj=pipeline +step +proj=cart +ellps=WGS84 "
        f"+step +proj=topocentric +ellps=WGS84 +lat_0={lat0} +lon_0={lon0} +h_0={h0}"
    )
    odom = {stamp: (x, y) for stamp, _f, _c, x, y in out["odom"]}
    fix_errors = []
    for stamp, lat, lon, alt, _status, _cov in fixes:
        if stamp in odom:
            e, n, _u = to_local.transform(lon, lat, alt)
            fix_errors.append(float(np.hypot(e - odom[stamp][0], n - odom[stamp][1])))
    waypoints = [w for i, w in enumerate(out["waypoints"]) if i == 0 or w != out["waypoints"][i - 1]]
    wp_errors = []
    for (lat, lon, alt), (x, y) in zip(geo_waypoints, waypoints):
        e, n, _u = to_local.transform(lon, lat, alt)
        wp_errors.append(float(np.hypot(e - x, n - y)))
    return {
        "fixes": len(fixes), "fixes_paired": len(fix_errors),
        "fix_max_error_m": max(fix_errors, default=None),
        "fix_status": sorted({f[4] for f in fixes}),
        "fix_covariance": fixes[0][5] if fixes else None,
        "geo_waypoints": len(geo_waypoints), "waypoints": len(waypoints),
        "waypoint_max_error_m": max(wp_errors, default=None),
    }


def empty():
    return {"counts": {}, "observations": [], "waypoints": [], "steps": [], "last": {},
            "odom": [], "tf": [], "tf_static": [], "rosout": {}, "rosout_dds": 0, "metrics": [], "fix": [], "waypoint_geo": []}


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
    origin = tuple(map(float, sys.argv[2:5])) if len(sys.argv) >= 5 else None
    for out in [via_mcap, via_dir, via_file]:
        out["grids"] = compare_grids(out.pop("last"))
        out["geo"] = check_geo(out, origin)
        out["tf"] = check_tf(out)
    problems = []
    for topic, g in via_mcap["grids"].items():
        if g["max_abs_difference"] != 0.0 or not g["same_place"]:
            problems.append(f"{topic} differs from its GridMap: {g}")
    if via_mcap["rosout_dds"]:
        problems.append(f"{via_mcap['rosout_dds']} /rosout records of the DDS libraries")
    for name, other in [("rosbags (directory)", via_dir), ("rosbags (bare .mcap)", via_file)]:
        for key in ["counts", "observations", "waypoints", "steps", "grids", "tf", "rosout", "geo",
                    "metrics"]:
            if other[key] != via_mcap[key]:
                problems.append(f"{name} and mcap-ros2-support disagree on {key}")
    print(json.dumps({"mcap_ros2": via_mcap, "rosbags_dir_counts": via_dir["counts"],
                      "rosbags_file_counts": via_file["counts"], "metadata": metadata,
                      "problems": problems}))
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
