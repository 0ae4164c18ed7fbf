"""An independent client of the Foxglove WebSocket protocol (the `websockets` package, with the
message framing written here from the protocol's specification, foxglove/ws-protocol v1).

Usage: foxglove_client.py URL TOPIC [SECONDS]

Connects to URL (asking for the Foxglove SDK's subprotocol and the older one), reads the server
info and the advertised channels, subscribes TOPIC, waits up to SECONDS (default 60) for one
message on it and decodes its payload with mcap-ros2-support from the schema the channel
advertised. Prints one JSON object: the server's name, the subprotocol agreed, the channels
(topic, encoding, schema name, schema encoding) and the decoded message's fields that the tests
look at (for a foxglove_msgs/Grid: size, cell size, frame, pose, fields and each field's range).
Exit status 1 if it cannot connect, TOPIC is not advertised or no message comes in time.
"""

import json
import struct
import sys
import time

import numpy as np
from mcap_ros2._dynamic import generate_dynamic
from websockets.sync.client import connect

MESSAGE_DATA = 0x01  # server binary opcode: uint32 subscription id, uint64 log time, payload


def summary_of(msg, schema_name):
    if schema_name != "foxglove_msgs/msg/Grid":
        return {"repr": repr(msg)[:2000]}
    data = np.frombuffer(bytes(bytearray(msg.data)), dtype=np.uint8)
    rows = len(data) // int(msg.row_stride)
    fields = {}
    for f in msg.fields:
        values = np.array(
            [
                data[r * msg.row_stride + c * msg.cell_stride + f.offset :][:4].view("<f4")[0]
                for r in range(rows)
                for c in range(msg.column_count)
            ]
        )
        fields[f.name] = {"type": int(f.type), "min": float(values.min()), "max": float(values.max())}
    return {
        "frame_id": msg.frame_id,
        "column_count": int(msg.column_count),
        "rows": rows,
        "cell_size": [float(msg.cell_size.x), float(msg.cell_size.y)],
        "pose": [float(msg.pose.position.x), float(msg.pose.position.y)],
        "fields": [f.name for f in msg.fields],
        "ranges": fields,
    }


def main():
    url, topic = sys.argv[1], sys.argv[2]
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 60.0
    deadline = time.monotonic() + seconds
    ws = None
    while ws is None:
        try:
            ws = connect(url, subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                         open_timeout=5, max_size=None)
        except OSError as e:
            if time.monotonic() > deadline:
                raise SystemExit(f"cannot connect to {url}: {e}")
            time.sleep(0.5)
    server, channels, wanted = None, {}, None
    with ws:
        while time.monotonic() < deadline:
            try:
                frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
            except TimeoutError:
                break
            if isinstance(frame, str):
                op = json.loads(frame)
                if op.get("op") == "serverInfo":
                    server = op.get("name")
                elif op.get("op") == "advertise":
                    for c in op["channels"]:
                        channels[c["id"]] = c
                        if c["topic"] == topic and wanted is None:
                            wanted = c
                            ws.send(json.dumps({"op": "subscribe",
                                                "subscriptions": [{"id": 7, "channelId": c["id"]}]}))
                continue
            if frame[0] != MESSAGE_DATA or wanted is None:
                continue
            (subscription,) = struct.unpack_from("<I", frame, 1)
            if subscription != 7:
                continue
            payload = frame[1 + 4 + 8 :]
            decoders = generate_dynamic(wanted["schemaName"], wanted["schema"])
            name = wanted["schemaName"]
            decode = decoders.get(name) or decoders[name.replace("/msg/", "/")]
            print(json.dumps({
                "server": server,
                "subprotocol": ws.subprotocol,
                "channels": sorted(
                    [c["topic"], c["encoding"], c["schemaName"], c.get("schemaEncoding")]
                    for c in channels.values()
                ),
                "message": summary_of(decode(payload), name),
            }))
            return
    raise SystemExit(
        f"no message on {topic} within {seconds} s (advertised: {sorted(c['topic'] for c in channels.values())})"
    )


if __name__ == "__main__":
    main()
