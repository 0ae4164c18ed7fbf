#!/usr/bin/env python3
"""Captures the RTPS traffic of one ROS domain on the loopback and looks for byte strings in it.

Usage: capture_rtps.py --domain D --seconds S [--vendor HEX] NEEDLE_HEX...

A raw packet socket on `lo` (Linux AF_PACKET; needs CAP_NET_RAW) reads every IPv4 UDP datagram
whose destination port is one of the domain's RTPS ports (7400 + 250 D ... + 249, the RTPS
spec's port mapping) for S seconds or until SIGINT/SIGTERM, and counts, per needle, the
datagrams that contain it. --vendor: only RTPS messages of that vendor id (the header's bytes
6-7, in clear even in a secured message: 0112 is rustdds, 0110 Cyclone DDS). Prints one JSON object: {"datagrams": n, "bytes": b, "found":
{needle_hex: datagrams}}.
"""

import argparse
import json
import select
import signal
import socket
import struct
import sys
import time

ETH_P_ALL = 0x0003


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--seconds", type=float, required=True)
    ap.add_argument("--vendor", default=None)
    ap.add_argument("needles", nargs="+")
    args = ap.parse_args()
    needles = {n: bytes.fromhex(n) for n in args.needles}
    vendor = bytes.fromhex(args.vendor) if args.vendor else None
    low = 7400 + 250 * args.domain
    high = low + 249
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    s.bind(("lo", 0))
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(True))
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    found = {n: 0 for n in needles}
    datagrams = total = 0
    print(json.dumps({"listening": [low, high]}), file=sys.stderr, flush=True)
    deadline = time.monotonic() + args.seconds
    while not stop and time.monotonic() < deadline:
        ready, _, _ = select.select([s], [], [], 0.2)
        if not ready:
            continue
        frame, addr = s.recvfrom(65535)
        # Outgoing copies only (each loopback datagram is seen going out and coming in).
        if addr[2] != socket.PACKET_OUTGOING:
            continue
        ip = frame[14:]  # lo frames carry an Ethernet header of zeros
        if len(ip) < 28 or ip[0] >> 4 != 4 or ip[9] != 17:
            continue
        ihl = (ip[0] & 0x0F) * 4
        dport = struct.unpack("!H", ip[ihl + 2:ihl + 4])[0]
        if not low <= dport <= high:
            continue
        payload = ip[ihl + 8:]
        if vendor is not None and (payload[:4] != b"RTPS" or payload[6:8] != vendor):
            continue
        datagrams += 1
        total += len(payload)
        for n, b in needles.items():
            if b in payload:
                found[n] += 1
    print(json.dumps({"datagrams": datagrams, "bytes": total, "found": found}), flush=True)


if __name__ == "__main__":
    main()
