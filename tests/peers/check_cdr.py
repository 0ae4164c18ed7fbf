"""Independent check of the Rust CDR encoder and ros2msg schemas.

Reads samples written by tests/peer_cdr.rs: for every message, the type name, our schema text,
our field values (JSON) and our CDR bytes. Two independent implementations judge them:
  * rosbags (its own ROS 2 Humble type store; grid_map_msgs and foxglove_msgs registered from
    the upstream definitions written out below, not from our copy; asv_msgs from our .msg files, which are
    their definition: what a ROS 2 system builds with rosidl):
    decodes our bytes to the same values and re-encodes them to the same bytes; its generated
    message definition lists the same fields in the same order as our schema text;
  * mcap-ros2-support: parses our schema text, decodes our bytes to the same values and
    re-encodes them to the same bytes.
Exit status 0 only if every sample passes both.
"""

import json
import re
import sys
from pathlib import Path

import numpy as np
from mcap_ros2._dynamic import generate_dynamic, serialize_dynamic
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

ROOT = Path(__file__).resolve().parents[2]
# grid_map_msgs as upstream defines it (ANYbotics/grid_map, ROS 2 branch: GridMap.msg at
# 075e029d, GridMapInfo.msg at d12ab7f0; comments dropped), independent of our copy in
# msgs/interfaces, which must list the same fields.
UPSTREAM = {
    "grid_map_msgs/msg/GridMapInfo": (
        "float64 resolution\nfloat64 length_x\nfloat64 length_y\ngeometry_msgs/Pose pose\n",
        ROOT / "msgs/interfaces/grid_map_msgs/msg/GridMapInfo.msg",
    ),
    "grid_map_msgs/msg/GridMap": (
        "std_msgs/Header header\nGridMapInfo info\nstring[] layers\nstring[] basic_layers\n"
        "std_msgs/Float32MultiArray[] data\nuint16 outer_start_index\nuint16 inner_start_index\n",
        ROOT / "msgs/interfaces/grid_map_msgs/msg/GridMap.msg",
    ),
    # foxglove_msgs as Foxglove defines it (foxglove/schemas, ros_foxglove_msgs/ros2 at dd8b4f38;
    # comments and constants dropped).
    "foxglove_msgs/msg/Vector2": (
        "float64 x\nfloat64 y\n",
        ROOT / "msgs/interfaces/foxglove_msgs/msg/Vector2.msg",
    ),
    "foxglove_msgs/msg/PackedElementField": (
        "string name\nuint32 offset\nuint8 type\n",
        ROOT / "msgs/interfaces/foxglove_msgs/msg/PackedElementField.msg",
    ),
    "foxglove_msgs/msg/Grid": (
        "builtin_interfaces/Time timestamp\nstring frame_id\ngeometry_msgs/Pose pose\n"
        "uint32 column_count\nfoxglove_msgs/Vector2 cell_size\nuint32 row_stride\n"
        "uint32 cell_stride\nfoxglove_msgs/PackedElementField[] fields\nuint8[] data\n",
        ROOT / "msgs/interfaces/foxglove_msgs/msg/Grid.msg",
    ),
    # geographic_msgs as ros-geographic-info defines it (geographic_msgs/msg, ROS 2 branch;
    # comments dropped): not in rosbags' Humble store.
    "geographic_msgs/msg/GeoPoint": (
        "float64 latitude\nfloat64 longitude\nfloat64 altitude\n",
        ROOT / "msgs/interfaces/geographic_msgs/msg/GeoPoint.msg",
    ),
    "geographic_msgs/msg/GeoPose": (
        "GeoPoint position\ngeometry_msgs/Quaternion orientation\n",
        ROOT / "msgs/interfaces/geographic_msgs/msg/GeoPose.msg",
    ),
    "geographic_msgs/msg/GeoPoseStamped": (
        "std_msgs/Header header\nGeoPose pose\n",
        ROOT / "msgs/interfaces/geographic_msgs/msg/GeoPoseStamped.msg",
    ),
}
CUSTOM = {
    "asv_msgs/msg/Observation": ROOT / "msgs/msg/Observation.msg",
    "asv_msgs/msg/MissionStatus": ROOT / "msgs/msg/MissionStatus.msg",
    "asv_msgs/msg/MapInfo": ROOT / "msgs/msg/MapInfo.msg",
    "asv_msgs/msg/MapMetrics": ROOT / "msgs/msg/MapMetrics.msg",
}


def same(ours, theirs, path, errors):
    """Compares our JSON value with a decoded message, exactly (float32 compared as float32)."""
    if isinstance(theirs, np.ndarray):
        try:
            want = np.asarray(ours, dtype=theirs.dtype)
        except OverflowError:
            # `byte` is an octet; a reader may hand it out as int8: compare the bits.
            want = np.asarray(ours, dtype=np.uint8).view(theirs.dtype)
        if want.shape != theirs.shape or not np.array_equal(want, theirs):
            errors.append(f"{path}: array differs ({want.shape} vs {theirs.shape})")
        return
    if isinstance(ours, dict):
        for key, value in ours.items():
            if isinstance(theirs, dict):
                sub = theirs.get(key)
            else:
                sub = getattr(theirs, key, None)
            same(value, sub, f"{path}.{key}", errors)
        return
    if isinstance(ours, list):
        theirs = list(theirs) if theirs is not None else None
        if theirs is None or len(theirs) != len(ours):
            errors.append(f"{path}: length {len(ours)} vs {None if theirs is None else len(theirs)}")
            return
        for i, (a, b) in enumerate(zip(ours, theirs)):
            same(a, b, f"{path}[{i}]", errors)
        return
    if isinstance(ours, float) or isinstance(theirs, (float, np.floating)):
        a, b = float(ours), float(theirs)
        if a != b and np.float32(a) != np.float32(b):
            errors.append(f"{path}: {a!r} vs {b!r}")
        return
    if ours != theirs:
        errors.append(f"{path}: {ours!r} vs {theirs!r}")


PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}


def fields_of(schema_text, type_name):
    """(type, name) lines of every definition in a ros2msg text, comments and defaults dropped,
    relative type names resolved against the package of the definition they appear in."""
    out = []
    package = type_name.split("/")[0]
    for line in schema_text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or re.fullmatch(r"=+", line):
            continue
        if line.startswith("MSG: "):
            name = line[5:].strip()
            package = name.split("/")[0]
            out.append(("MSG", name))
            continue
        parts = line.split()
        if len(parts) > 1 and "=" in parts[1]:
            continue  # constants
        ftype, fname = parts[0], parts[1]
        base = re.split(r"[\[<]", ftype, maxsplit=1)[0]
        if base not in PRIMITIVES and "/" not in base:
            ftype = f"{package}/{ftype}"
        out.append((ftype, fname))
    return out


def main():
    samples = json.loads(Path(sys.argv[1]).read_text())
    store = get_typestore(Stores.ROS2_HUMBLE)
    types = {}
    upstream_failures = 0
    for name, (text, ours) in UPSTREAM.items():
        types.update(get_types_from_msg(text, name))
        if fields_of(ours.read_text(), name) != fields_of(text, name):
            print(f"FAIL {ours} differs from upstream {name}")
            upstream_failures += 1
    print(f"{len(UPSTREAM) - upstream_failures}/{len(UPSTREAM)} of our copies of upstream definitions list upstream's fields")
    for name, path in CUSTOM.items():
        types.update(get_types_from_msg(path.read_text(), name))
    store.register(types)

    failures = 0
    for sample in samples:
        name, schema, value = sample["type"], sample["schema"], sample["value"]
        ours = bytes.fromhex(sample["cdr_hex"])
        errors = []

        # rosbags
        msg = store.deserialize_cdr(ours, name)
        same(value, msg, "rosbags", errors)
        again = store.serialize_cdr(msg, name)
        if bytes(again) != ours:
            errors.append(f"rosbags re-encodes to different bytes ({len(again)} vs {len(ours)})")
        if store.hash_rihs01(name) != sample["type_hash"]:
            errors.append(f"RIHS01 type hash differs: ours {sample['type_hash']}, rosbags {store.hash_rihs01(name)}")
        theirs_def, _ = store.generate_msgdef(name, ros_version=2)
        if fields_of(theirs_def, name) != fields_of(schema, name):
            errors.append(
                f"schema fields differ from rosbags':\n ours:   {fields_of(schema, name)}\n theirs: {fields_of(theirs_def, name)}"
            )

        # mcap-ros2-support, driven by our schema text alone
        decoders = generate_dynamic(name, schema)
        encoders = serialize_dynamic(name, schema)
        key = name if name in decoders else name.replace("/msg/", "/")
        decoded = decoders[key](ours)
        same(value, decoded, "mcap_ros2", errors)
        again = encoders[key](decoded)
        if bytes(again) != ours:
            errors.append(f"mcap_ros2 re-encodes to different bytes ({len(again)} vs {len(ours)})")

        status = "ok" if not errors else "FAIL"
        print(f"{status:4} {sample['label']} ({name}, {len(ours)} bytes)")
        for e in errors[:10]:
            print(f"     {e}")
        failures += bool(errors)
    print(f"{len(samples) - failures}/{len(samples)} samples agree with rosbags and mcap-ros2-support")
    sys.exit(1 if failures or upstream_failures else 0)


if __name__ == "__main__":
    main()
