#!/usr/bin/env python3
"""Independent DDS interop peer built on Eclipse Cyclone DDS (PyPI ``cyclonedds``).

It speaks the ROS 2 DDS conventions that the Rust stack (rustdds) uses: topics
``rt/<namespace>/<name>``, type names ``<pkg>::msg::dds_::<Type>_``, classic CDR
(XCDR1, little endian), RELIABLE.  Cyclone is pinned to the loopback: interface
``lo``, no multicast, unicast discovery to 127.0.0.1 only.

Subcommands:

  listen  --namespace /asv --seconds S [--min-observations N --min-maps M --min-waypoints W]
      Subscribe observations, map and waypoint; stop after S seconds or when all
      minimums are met; print one JSON object on stdout:
      {"observations": [[seq, x, y, value], ...],
       "maps": [{"layers": [...], "stamp": [sec, nanosec], "resolution": r,
                 "length_x": lx, "sums": {layer: sum}, "max": {layer: max},
                 "len": {layer: n}}, ...],
       "waypoints": [[x, y], ...]}

  publish --namespace /asv --count K --seconds S [--maps M --waypoints W]
      Write K observations (sequence 0..K-1, cell centres of row 50, columns
      51..51+K-1 on a 25 m grid, value 0.5, noise_std 0.1, frame "map") once a
      subscriber has matched (waits up to S seconds), keep the participant
      alive 2 s, print {"published": K, "matched": bool}.  --bad: then a repeat of
      sequence 0 with the value 0.9 (a receiver keeps the first) and last a reading
      whose value is NaN (sequence K, column 51+K): a receiver that maps on each new
      reading has both counted by the map after the last.  --maps/--waypoints
      (default 0) additionally publish test GridMaps / PoseStamped waypoints;
      they exist only for self-testing ``listen``.  --hostile: first, from a second
      participant, samples on the observations topic under the Observation type's name whose
      bytes are not an Observation: one too short to be one, one whose frame_id claims
      2^31 - 1 bytes, and one of 4 kB of 0xff (a receiver must drop each, naming the topic,
      and keep running).

  flood   --namespace /asv --rate R --seconds S [--wait W] [--only-valid]
      Hostile and broken input for a running mission, from two participants of their own.
      Once a transient-local reader of observations has matched (waits up to W s): R valid
      observations per second for S seconds from one transient-local, keep-all writer (the
      sequence numbers 0, 1, ... that the mission's own sensor uses, cells all over the
      100 x 100 grid, values in [0.3, 0.7), never 0 or 1), then from the same writer readings
      of NaN, +inf, -inf, 1.5 and -0.25, one off the grid, a repeat of its sequence 0 with
      another value, and two far-future sequence numbers (2^63 and 2^64 - 2) with valid values;
      GridMaps that do not fit their grid (a layer of 99 values, more layers than data, zero
      resolution) on map, navigation_map and ground_truth; and on every topic a node of ours
      reads (observations, ground_truth, map, map_info, odom, arrival, navigation_map,
      waypoint, and status, which the launch's monitor reads) three samples under that topic's
      type name whose bytes are not that type (as --hostile), and on /clock one truncated Clock (a byte where it has eight;
      longer junk would be a valid Clock, a valid time). Prints {"valid": n, "unusable": n,
      "off_grid": 1, "repeats": 1, "far_future": 2, "seconds": s, "rate": r,
      "junk_topics": [...], "matched": bool}.
      --only-valid: the valid readings only, each value other than the first flood's at its
      sequence number (a second flooding process beside a first).

  vessel  --namespace /asv --field FIELD.npy --seconds S [--truth] [--speed V --noise-std N --seed K]
      A foreign vessel under our planner (the README's vessel contract, nothing of sensor_sim
      or waypoint_follower): starts at the centre cell, publishes a navigation map of open
      water (latched), odometry in frame odom (child base_link) at 20 Hz, and drives to each
      waypoint it receives at V m/s (wall time) with its own kinematics (a turn-rate limit); on
      each segment of L cells it takes round(L) readings at even distances (where it is then),
      the last at the waypoint, of the field (``asv scenario --out FIELD.npy``: float32, rows = y) plus
      Gaussian noise of std N, clipped to [0, 1]; once within 0.5 m it publishes the waypoint
      on ``arrival``.  A waypoint sent again is harmless (no new readings; arrival said again).
      --truth: also publish the field as the ground truth (a simulated vessel's world).  Stops
      at the planner's final status or after S seconds; prints {"waypoints": [[x, y, sec,
      nanosec], ...], "observations": n, "finished": bool, "odometry": n}.

Only the JSON result goes to stdout; all logging goes to stderr.
"""

import argparse
import json
import math
import os
import signal
import sys
import time
import types

# --- Cyclone configuration: must be in the environment before the library ---
# --- creates its first domain (set before importing cyclonedds to be safe). ---
# Loopback only, no multicast, unicast SPDP to 127.0.0.1 participant indices 0..50.
_CYCLONE_XML = (
    '<CycloneDDS xmlns="https://cdds.io/config">'
    '<Domain id="any">'
    '<General>'
    '<Interfaces><NetworkInterface name="lo"/></Interfaces>'
    '<AllowMulticast>false</AllowMulticast>'
    '</General>'
    '<Discovery>'
    '<Peers><Peer address="127.0.0.1"/></Peers>'
    '<ParticipantIndex>auto</ParticipantIndex>'
    '<MaxAutoParticipantIndex>50</MaxAutoParticipantIndex>'
    '</Discovery>'
    '</Domain>'
    '</CycloneDDS>'
)
# Always override: never fall back to Cyclone's default (all-interface, multicast) config.
os.environ["CYCLONEDDS_URI"] = _CYCLONE_XML

from dataclasses import dataclass, field  # noqa: E402

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
import cyclonedds.idl.types as t  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


def log(*args):
    print("[cyclone_peer]", *args, file=sys.stderr, flush=True)


# ----------------------------------------------------------------- IDL types --
# Field order must follow the .msg definitions exactly (CDR is positional).

@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class Observation(IdlStruct, typename="asv_msgs::msg::dds_::Observation_"):
    header: Header = field(default_factory=Header)
    sequence: t.uint64 = 0
    position: Point = field(default_factory=Point)
    value: t.float32 = 0.0
    noise_std: t.float32 = 0.0


@dataclass
class HostileObservation(IdlStruct, typename="asv_msgs::msg::dds_::Observation_"):
    """Not an Observation: bytes that a receiver of the real type must refuse."""
    junk: t.sequence[t.uint32] = field(default_factory=list)


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: t.uint32 = 0
    stride: t.uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: t.sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: t.uint32 = 0


@dataclass
class Float32MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float32MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: t.sequence[t.float32] = field(default_factory=list)


@dataclass
class GridMapInfo(IdlStruct, typename="grid_map_msgs::msg::dds_::GridMapInfo_"):
    resolution: t.float64 = 0.0
    length_x: t.float64 = 0.0
    length_y: t.float64 = 0.0
    pose: Pose = field(default_factory=Pose)


@dataclass
class GridMap(IdlStruct, typename="grid_map_msgs::msg::dds_::GridMap_"):
    header: Header = field(default_factory=Header)
    info: GridMapInfo = field(default_factory=GridMapInfo)
    layers: t.sequence[str] = field(default_factory=list)
    basic_layers: t.sequence[str] = field(default_factory=list)
    data: t.sequence[Float32MultiArray] = field(default_factory=list)
    outer_start_index: t.uint16 = 0
    inner_start_index: t.uint16 = 0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class MissionStatus(IdlStruct, typename="asv_msgs::msg::dds_::MissionStatus_"):
    header: Header = field(default_factory=Header)
    step: t.uint32 = 0
    distance_travelled_m: t.float64 = 0.0
    budget_left_m: t.float64 = 0.0
    active_planner: str = ""
    active_model: str = ""
    observation_count: t.uint64 = 0
    finished: bool = False


# ---------------------------------------------------------------------- QoS --

def _qos(durability, depth):
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        durability,
        Policy.History.KeepLast(depth),
        # XCDR1 / classic CDR, as rustdds writes and expects.
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def qos_observations():
    return _qos(Policy.Durability.Volatile, 1000)


def qos_map():
    return _qos(Policy.Durability.TransientLocal, 1)


def qos_waypoint():
    return _qos(Policy.Durability.Volatile, 10)


def qos_status():
    return _qos(Policy.Durability.Volatile, 100)


# ------------------------------------------------------------------ helpers --

def topic_name(namespace, name):
    ns = (namespace or "").strip("/")
    return "rt/" + (ns + "/" if ns else "") + name


def domain_id():
    raw = os.environ.get("ROS_DOMAIN_ID", "").strip()
    return int(raw) if raw else 0


def make_participant():
    did = domain_id()
    log(f"domain {did}, loopback-only Cyclone config")
    return DomainParticipant(did)


def _valid(samples):
    # take() yields InvalidSample objects for state changes (no data); skip them.
    return [s for s in samples if isinstance(s, IdlStruct)]


# ------------------------------------------------------------------- listen --

def cmd_listen(args):
    dp = make_participant()
    t_obs = Topic(dp, topic_name(args.namespace, "observations"), Observation)
    t_map = Topic(dp, topic_name(args.namespace, "map"), GridMap)
    t_wp = Topic(dp, topic_name(args.namespace, "waypoint"), PoseStamped)
    r_obs = DataReader(dp, t_obs, qos=qos_observations())
    r_map = DataReader(dp, t_map, qos=qos_map())
    r_wp = DataReader(dp, t_wp, qos=qos_waypoint())
    log(f"listening on {t_obs.name}, {t_map.name}, {t_wp.name} for up to {args.seconds}s")

    observations, maps, waypoints = [], [], []
    # SIGINT / SIGTERM end the listening (the caller stops us when its mission is over).
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    start = time.monotonic()
    deadline = start + args.seconds
    first_at = None

    def done():
        return (len(observations) >= args.min_observations
                and len(maps) >= args.min_maps
                and len(waypoints) >= args.min_waypoints)

    while True:
        got = False
        for o in _valid(r_obs.take(N=1000)):
            got = True
            v = float(o.value)
            observations.append([int(o.sequence), float(o.position.x),
                                 float(o.position.y), v if math.isfinite(v) else None])
        for m in _valid(r_map.take(N=100)):
            got = True
            sums, lens, tops = {}, {}, {}
            for i, layer in enumerate(m.layers):
                d = list(m.data[i].data) if i < len(m.data) else []
                total = float(math.fsum(d))
                sums[layer] = total if math.isfinite(total) else None
                lens[layer] = len(d)
                top = float(max(d)) if d else None
                tops[layer] = top if top is not None and math.isfinite(top) else None
            maps.append({
                "layers": list(m.layers),
                "stamp": [int(m.header.stamp.sec), int(m.header.stamp.nanosec)],
                "resolution": float(m.info.resolution),
                "length_x": float(m.info.length_x),
                "sums": sums,
                "max": tops,
                "len": lens,
            })
        for w in _valid(r_wp.take(N=100)):
            got = True
            waypoints.append([float(w.pose.position.x), float(w.pose.position.y)])
        if got and first_at is None:
            first_at = time.monotonic() - start
            log(f"first sample after {first_at:.2f}s")
        # Minimums all zero means "run for the full --seconds".
        any_min = args.min_observations or args.min_maps or args.min_waypoints
        if any_min and done():
            log("all minimums reached")
            break
        if time.monotonic() >= deadline:
            log("time limit reached")
            break
        if stop and not got:
            log("stopped by a signal")
            break
        if not got:
            time.sleep(0.01)

    log(f"received {len(observations)} observations, {len(maps)} maps, {len(waypoints)} waypoints")
    # Strict JSON: a value that is not finite is written as null.
    print(json.dumps({"observations": observations, "maps": maps, "waypoints": waypoints},
                     allow_nan=False),
          flush=True)
    return 0


# ------------------------------------------------------------------ publish --

CELL = 25.0


def cell_centre(row, col):
    return (col + 0.5) * CELL, (row + 0.5) * CELL


def now_stamp():
    ns = time.time_ns()
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def wait_matched(writer, deadline):
    while time.monotonic() < deadline:
        if writer.get_matched_subscriptions():
            return True
        time.sleep(0.02)
    return bool(writer.get_matched_subscriptions())


def publish_hostile(namespace, seconds):
    """The --hostile samples, from a participant of their own (one type per topic name)."""
    dp = make_participant()
    w = DataWriter(dp, Topic(dp, topic_name(namespace, "observations"), HostileObservation),
                   qos=qos_observations())
    matched = wait_matched(w, time.monotonic() + seconds)
    # The reader may learn of this writer a moment after the writer learnt of it: samples
    # written before then would not be resent to a volatile reader.
    time.sleep(1.0)
    for junk in ([7], [2, 1, 0x7FFFFFFF], [0xFFFFFFFF] * 1000):
        w.write(HostileObservation(junk=junk))
    if matched and not w.wait_for_acks(duration(seconds=5)):
        log("warning: hostile samples not all acknowledged within 5s")
    log(f"wrote 3 hostile samples (matched {matched})")
    return dp


def cmd_publish(args):
    hostile = publish_hostile(args.namespace, args.seconds) if args.hostile else None
    dp = make_participant()
    t_obs = Topic(dp, topic_name(args.namespace, "observations"), Observation)
    w_obs = DataWriter(dp, t_obs, qos=qos_observations())
    writers = [w_obs]
    w_map = w_wp = None
    if args.maps > 0:
        w_map = DataWriter(dp, Topic(dp, topic_name(args.namespace, "map"), GridMap), qos=qos_map())
        writers.append(w_map)
    if args.waypoints > 0:
        w_wp = DataWriter(dp, Topic(dp, topic_name(args.namespace, "waypoint"), PoseStamped),
                          qos=qos_waypoint())
        writers.append(w_wp)

    start = time.monotonic()
    deadline = start + args.seconds
    log(f"waiting up to {args.seconds}s for a subscriber on {t_obs.name}")
    matched = wait_matched(w_obs, deadline)
    if matched:
        log(f"matched after {time.monotonic() - start:.2f}s")
        for w in writers[1:]:
            wait_matched(w, deadline)
    else:
        log("no subscriber matched; publishing anyway")

    for i in range(args.count):
        x, y = cell_centre(50, 51 + i)
        w_obs.write(Observation(
            header=Header(stamp=now_stamp(), frame_id="map"),
            sequence=i,
            position=Point(x=x, y=y, z=0.0),
            value=0.5,
            noise_std=0.1,
        ))
    if args.bad:
        # The repeat first: a repeat is no new reading, so a map made on new readings counts it
        # only with the next one (the NaN, which is new and rejected).
        x, y = cell_centre(50, 51)
        w_obs.write(Observation(header=Header(stamp=now_stamp(), frame_id="map"),
                                sequence=0, position=Point(x=x, y=y, z=0.0),
                                value=0.9, noise_std=0.1))
        x, y = cell_centre(50, 51 + args.count)
        w_obs.write(Observation(header=Header(stamp=now_stamp(), frame_id="map"),
                                sequence=args.count, position=Point(x=x, y=y, z=0.0),
                                value=float("nan"), noise_std=0.1))
    for k in range(args.maps):
        n = 4 * 4
        layers = ["mean", "variance"]
        data = [Float32MultiArray(
            layout=MultiArrayLayout(dim=[
                MultiArrayDimension(label="column_index", size=4, stride=n),
                MultiArrayDimension(label="row_index", size=4, stride=4)]),
            data=[float(j + k) * (li + 1) * 0.25 for j in range(n)])
            for li, _ in enumerate(layers)]
        w_map.write(GridMap(
            header=Header(stamp=Time(sec=100 + k, nanosec=5), frame_id="map"),
            info=GridMapInfo(resolution=CELL, length_x=4 * CELL, length_y=4 * CELL),
            layers=layers, basic_layers=[], data=data))
    for k in range(args.waypoints):
        x, y = cell_centre(10 + k, 20 + k)
        w_wp.write(PoseStamped(header=Header(stamp=now_stamp(), frame_id="map"),
                               pose=Pose(position=Point(x=x, y=y))))
    log(f"wrote {args.count} observations, {args.maps} maps, {args.waypoints} waypoints")

    if matched:
        for w in writers:
            if not w.wait_for_acks(duration(seconds=5)):
                log("warning: not all samples acknowledged within 5s")
    # Keep the participant (and writer history) alive so reliable delivery completes.
    time.sleep(2.0)
    del hostile  # kept alive until here, so its samples were delivered
    print(json.dumps({"published": args.count, "matched": bool(matched)}), flush=True)
    return 0



# -------------------------------------------------------------------- flood --

# The topics a node of ours reads, with their type names (junk goes to each).
INPUT_TOPICS = {
    "observations": "asv_msgs::msg::dds_::Observation_",
    "ground_truth": "grid_map_msgs::msg::dds_::GridMap_",
    "map": "grid_map_msgs::msg::dds_::GridMap_",
    "map_info": "asv_msgs::msg::dds_::MapInfo_",
    "odom": "nav_msgs::msg::dds_::Odometry_",
    "arrival": "geometry_msgs::msg::dds_::PoseStamped_",
    "navigation_map": "grid_map_msgs::msg::dds_::GridMap_",
    "waypoint": "geometry_msgs::msg::dds_::PoseStamped_",
    "status": "asv_msgs::msg::dds_::MissionStatus_",
}
JUNK = ([7], [2, 1, 0x7FFFFFFF], [0xFFFFFFFF] * 1000)


def qos_each_kept(count):
    """A latched writer that keeps its last `count` samples: several written in a row all reach
    a reader (a writer keeping only its last would replace one not yet acknowledged)."""
    return _qos(Policy.Durability.TransientLocal, count)


def junk_type(typename):
    """A type named `typename` whose bytes are not that type: a sequence of uint32."""
    body = {"__annotations__": {"junk": t.sequence[t.uint32]},
            "junk": field(default_factory=list)}
    cls = types.new_class("Junk", (IdlStruct,), {"typename": typename},
                          lambda ns: ns.update(body))
    return dataclass(cls)


@dataclass
class TruncatedClock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    """One byte where a Clock has eight: a truncated Clock (any 8 bytes would be a valid one)."""
    junk: t.uint8 = 0


def latched_keep_all():
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal,
        Policy.History.KeepAll,
        Policy.DataRepresentation(use_cdrv0_representation=True),
    )


def misfit_maps(layers):
    """GridMaps on the 100 x 100 grid of 25 m cells that do not fit it."""
    n = 100 * 100
    info = GridMapInfo(resolution=CELL, length_x=100 * CELL, length_y=100 * CELL)

    def array(k):
        return Float32MultiArray(layout=MultiArrayLayout(dim=[
            MultiArrayDimension(label="column_index", size=100, stride=n),
            MultiArrayDimension(label="row_index", size=100, stride=100)]),
            data=[0.5] * k)

    header = Header(stamp=now_stamp(), frame_id="map")
    return [
        GridMap(header=header, info=info, layers=layers, data=[array(99) for _ in layers]),
        GridMap(header=header, info=info, layers=layers + ["extra"], data=[array(n) for _ in layers]),
        GridMap(header=header, info=GridMapInfo(resolution=0.0, length_x=100 * CELL,
                                                length_y=100 * CELL),
                layers=layers, data=[array(n) for _ in layers]),
    ]


def cmd_flood(args):
    # The hostile writers (junk CDR on every input topic, a truncated clock, misfit maps) only
    # when the hostile part follows: a flood of valid readings alone (--only-valid) is one writer.
    if not args.only_valid:
        junk_dp = make_participant()
        junk_types = {name: junk_type(typename) for name, typename in INPUT_TOPICS.items()}
        junk_writers = {name: DataWriter(junk_dp, Topic(junk_dp, topic_name(args.namespace, name),
                                                        junk_types[name]),
                                         qos=qos_each_kept(len(JUNK)))
                        for name in INPUT_TOPICS}
        clock_writer = DataWriter(junk_dp, Topic(junk_dp, "rt/clock", TruncatedClock),
                                  qos=qos_map())
    dp = make_participant()
    w = DataWriter(dp, Topic(dp, topic_name(args.namespace, "observations"), Observation),
                   qos=latched_keep_all())
    if not args.only_valid:
        map_writers = {name: DataWriter(dp, Topic(dp, topic_name(args.namespace, name), GridMap),
                                        qos=qos_each_kept(3))
                       for name in ("map", "navigation_map", "ground_truth")}
    matched = wait_matched(w, time.monotonic() + args.wait)
    log(f"flood: matched {matched}; {args.rate}/s for {args.seconds} s")

    def write(sequence, row, col, value):
        x, y = cell_centre(row, col)
        w.write(Observation(header=Header(stamp=now_stamp(), frame_id="map"), sequence=sequence,
                            position=Point(x=x, y=y, z=0.0), value=value, noise_std=0.1))

    total = int(args.rate * args.seconds)
    # A second flood's values differ from the first's at every sequence number (the very same
    # reading under the same number from another writer would be a resend, kept once).
    shift = 500 if args.only_valid else 0
    start = time.monotonic()
    i = 0
    while i < total:
        due = min(total, int(args.rate * (time.monotonic() - start)) + 1)
        while i < due:
            write(i, i % 100, (i // 100) % 100, 0.3 + 0.4 * (((i + shift) * 7919) % 1000) / 1000)
            i += 1
        time.sleep(0.001)
    seconds = time.monotonic() - start
    if args.only_valid:
        if matched and not w.wait_for_acks(duration(seconds=30)):
            log("warning: not all readings acknowledged within 30 s")
        time.sleep(2.0)
        print(json.dumps({"valid": total, "seconds": seconds, "rate": total / seconds,
                          "matched": bool(matched)}), flush=True)
        return 0
    unusable = [float("nan"), float("inf"), float("-inf"), 1.5, -0.25]
    for k, value in enumerate(unusable):
        write(total + k, 10, 10 + k, value)
    x, y = cell_centre(0, 0)
    w.write(Observation(header=Header(stamp=now_stamp(), frame_id="map"),
                        sequence=total + len(unusable), position=Point(x=-x, y=1e9, z=0.0),
                        value=0.5, noise_std=0.1))
    write(0, 0, 0, 0.55)  # its own sequence 0 again, another value
    for k, sequence in enumerate((2 ** 63, 2 ** 64 - 2)):
        write(sequence, 20, 20 + k, 0.45)
    for name, maps in (("map", ["mean", "epistemic", "aleatoric", "observations", "rejected"]),
                       ("navigation_map", ["water"]), ("ground_truth", ["ground_truth"])):
        for m in misfit_maps(maps):
            map_writers[name].write(m)
    for name, junk_writer in junk_writers.items():
        for junk in JUNK:
            junk_writer.write(junk_types[name](junk=junk))
    clock_writer.write(TruncatedClock(junk=7))
    for writer in [w, *map_writers.values(), *junk_writers.values(), clock_writer]:
        if writer.get_matched_subscriptions() and not writer.wait_for_acks(duration(seconds=30)):
            log(f"warning: not all samples on {writer.topic.name} acknowledged within 30 s")
    time.sleep(2.0)
    log(f"flood: {total} valid readings in {seconds:.1f} s, then the hostile ones")
    print(json.dumps({"valid": total, "unusable": len(unusable), "off_grid": 1, "repeats": 1,
                      "far_future": 2, "seconds": seconds, "rate": total / seconds,
                      "junk_topics": list(INPUT_TOPICS), "matched": bool(matched)}), flush=True)
    return 0


# ------------------------------------------------------------------- vessel --

def grid_map(layer, values, n, stamp):
    """A GridMap of one row-major n x n layer, by grid_map's conventions (as the README says:
    centred pose, data column-major from the +x, +y corner, i.e. the row-major values reversed)."""
    length = n * CELL
    return GridMap(
        header=Header(stamp=stamp, frame_id="map"),
        info=GridMapInfo(resolution=CELL, length_x=length, length_y=length,
                         pose=Pose(position=Point(x=length / 2, y=length / 2))),
        layers=[layer], basic_layers=[],
        data=[Float32MultiArray(
            layout=MultiArrayLayout(dim=[
                MultiArrayDimension(label="column_index", size=n, stride=n * n),
                MultiArrayDimension(label="row_index", size=n, stride=n)]),
            data=[float(v) for v in reversed(values)])])


def cmd_vessel(args):
    import numpy as np

    field_ = np.load(args.field).astype(np.float64)
    n = field_.shape[0]
    if field_.shape != (n, n):
        raise SystemExit(f"{args.field}: not a square field ({field_.shape})")
    rng = np.random.default_rng(args.seed)
    dp = make_participant()
    ns = args.namespace

    def writer(name, typ, qos):
        return DataWriter(dp, Topic(dp, topic_name(ns, name), typ), qos=qos)

    w_odom = writer("odom", Odometry, _qos(Policy.Durability.Volatile, 10))
    w_arrival = writer("arrival", PoseStamped, qos_waypoint())
    w_obs = writer("observations", Observation, qos_observations())
    w_nav = writer("navigation_map", GridMap, qos_map())
    r_wp = DataReader(dp, Topic(dp, topic_name(ns, "waypoint"), PoseStamped), qos=qos_waypoint())
    r_status = DataReader(dp, Topic(dp, topic_name(ns, "status"), MissionStatus),
                          qos=qos_status())
    # The vessel's chart: open water (latched for the planner, whenever it starts).
    w_nav.write(grid_map("water", [1.0] * (n * n), n, now_stamp()))
    if args.truth:
        w_truth = writer("ground_truth", GridMap, qos_map())
        w_truth.write(grid_map("ground_truth", field_.reshape(-1).tolist(), n, now_stamp()))

    x, y = cell_centre(n // 2, n // 2)
    heading = 0.0
    segment = None  # (x0, y0, x1, y1, readings, readings_taken)
    target = None
    reached = None  # the waypoint just reached, said on `arrival` after this tick's odometry
    seq = 0
    waypoints, odometry = [], 0
    finished = False
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    dt = 0.05
    max_turn = math.radians(720.0) * dt  # turn-rate limit per tick
    deadline = time.monotonic() + args.seconds
    log(f"vessel at ({x}, {y}) on {n}x{n} cells of {CELL} m, {args.speed} m/s")

    def read(px, py):
        nonlocal seq
        col, row = min(int(px // CELL), n - 1), min(int(py // CELL), n - 1)
        value = float(np.clip(field_[row, col] + rng.normal(0.0, args.noise_std), 0.0, 1.0))
        cx, cy = cell_centre(row, col)
        w_obs.write(Observation(header=Header(stamp=now_stamp(), frame_id="map"), sequence=seq,
                                position=Point(x=cx, y=cy), value=value,
                                noise_std=args.noise_std))
        seq += 1

    def arrived_at(tx, ty):
        w_arrival.write(PoseStamped(header=Header(stamp=now_stamp(), frame_id="map"),
                                    pose=Pose(position=Point(x=tx, y=ty))))

    while not stop and time.monotonic() < deadline and not finished:
        tick = time.monotonic()
        for w in _valid(r_wp.take(N=100)):
            tx, ty = float(w.pose.position.x), float(w.pose.position.y)
            waypoints.append([tx, ty, int(w.header.stamp.sec), int(w.header.stamp.nanosec)])
            if not (math.isfinite(tx) and math.isfinite(ty)):
                log(f"ignored a waypoint that is not finite: {tx}, {ty}")
                continue
            if target == (tx, ty):
                continue  # sent again while on the way: nothing changes
            if segment is None and math.hypot(tx - x, ty - y) < 0.5:
                arrived_at(tx, ty)  # sent again after arriving: say so again
                continue
            target = (tx, ty)
            cells = math.hypot(tx - x, ty - y) / CELL
            segment = [x, y, tx, ty, max(1, round(cells)), 0]
        for s in _valid(r_status.take(N=100)):
            finished = finished or bool(s.finished)
        speed = 0.0
        if segment is not None:
            x0, y0, tx, ty, k, taken = segment
            want = math.atan2(ty - y, tx - x)
            turn = (want - heading + math.pi) % (2 * math.pi) - math.pi
            heading += max(-max_turn, min(max_turn, turn))
            # Full speed when facing the waypoint, slower while turning towards it.
            step = min(args.speed * dt * max(0.0, math.cos(turn)), math.hypot(tx - x, ty - y))
            x, y = x + step * math.cos(heading), y + step * math.sin(heading)
            speed = step / dt
            length = math.hypot(tx - x0, ty - y0)
            # Readings at even distances along the segment, by the distance now from its end.
            remaining = math.hypot(tx - x, ty - y)
            while taken < k - 1 and length - remaining >= length * (taken + 1) / k:
                read(x, y)  # where the vessel is (a tick moves it less than a cell)
                taken += 1
            segment[5] = taken
            if remaining < 0.5:
                x, y = tx, ty
                read(tx, ty)
                segment, target, reached = None, None, (tx, ty)
        stamp = now_stamp()
        w_odom.write(Odometry(
            header=Header(stamp=stamp, frame_id="odom"), child_frame_id="base_link",
            pose=PoseWithCovariance(pose=Pose(
                position=Point(x=x, y=y),
                orientation=Quaternion(z=math.sin(heading / 2), w=math.cos(heading / 2)))),
            twist=TwistWithCovariance(twist=Twist(linear=Vector3(x=speed)))))
        odometry += 1
        if reached is not None:
            # Arrival after the odometry at the waypoint (its readings are out by then).
            arrived_at(*reached)
            reached = None
        time.sleep(max(0.0, dt - (time.monotonic() - tick)))

    log(f"vessel: {len(waypoints)} waypoints, {seq} readings, finished {finished}")
    print(json.dumps({"waypoints": waypoints, "observations": seq, "finished": finished,
                      "odometry": odometry}), flush=True)
    return 0

# --------------------------------------------------------------------- main --

def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)

    lp = sub.add_parser("listen")
    lp.add_argument("--namespace", default="/asv")
    lp.add_argument("--seconds", type=float, required=True)
    lp.add_argument("--min-observations", type=int, default=0)
    lp.add_argument("--min-maps", type=int, default=0)
    lp.add_argument("--min-waypoints", type=int, default=0)

    pp = sub.add_parser("publish")
    pp.add_argument("--namespace", default="/asv")
    pp.add_argument("--count", type=int, required=True)
    pp.add_argument("--seconds", type=float, required=True)
    pp.add_argument("--bad", action="store_true")
    pp.add_argument("--hostile", action="store_true")
    pp.add_argument("--maps", type=int, default=0, help=argparse.SUPPRESS)
    pp.add_argument("--waypoints", type=int, default=0, help=argparse.SUPPRESS)

    fp = sub.add_parser("flood")
    fp.add_argument("--namespace", default="/asv")
    fp.add_argument("--rate", type=float, default=10000.0)
    fp.add_argument("--seconds", type=float, default=10.0)
    fp.add_argument("--wait", type=float, default=60.0)
    fp.add_argument("--only-valid", action="store_true")

    vp = sub.add_parser("vessel")
    vp.add_argument("--namespace", default="/asv")
    vp.add_argument("--field", required=True)
    vp.add_argument("--seconds", type=float, required=True)
    vp.add_argument("--truth", action="store_true")
    vp.add_argument("--speed", type=float, default=150.0)
    vp.add_argument("--noise-std", type=float, default=0.1)
    vp.add_argument("--seed", type=int, default=1)

    args = ap.parse_args(argv)
    if args.cmd == "listen":
        return cmd_listen(args)
    if args.cmd == "vessel":
        return cmd_vessel(args)
    if args.cmd == "flood":
        return cmd_flood(args)
    return cmd_publish(args)


if __name__ == "__main__":
    sys.exit(main())
