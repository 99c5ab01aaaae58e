#!/usr/bin/env python3
"""A client of the Foxglove WebSocket protocol, written from its public description
(github.com/foxglove/ws-protocol, docs/spec.md; the Foxglove SDK's server names the same
protocol ``foxglove.sdk.v1``, the spec ``foxglove.websocket.v1``: both are offered), for the live view
(``efds-live``): it connects, reads ``serverInfo`` and ``advertise``, subscribes to the
named topics, collects the binary message frames (opcode 0x01: subscription id u32 LE,
log time u64 LE, payload) for a while and prints one JSON line: the advertised channels,
and per subscribed topic the message count, the rate over the log times and the first
message whose fields differ from the channel's JSON schema (python/tools/check_recording.py).

    python3 python/tools/foxglove_client.py ws://127.0.0.1:8765 --seconds 3 \
        --topics vehicle_motion platform_pose

Exit status 0 on success, 1 when the server cannot be reached or a message does not match
its schema, 2 when the ``websockets`` package is missing.
"""

import argparse
import json
import os
import struct
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_recording import schema_mismatch  # noqa: E402

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("url")
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--topics", nargs="*", default=[])
    parser.add_argument("--connect-timeout", type=float, default=15.0)
    args = parser.parse_args()
    try:
        from websockets.sync.client import connect
    except ImportError:
        print("the websockets package is missing: pip install websockets", file=sys.stderr)
        return 2

    deadline = time.monotonic() + args.connect_timeout
    while True:
        try:
            ws = connect(args.url, subprotocols=SUBPROTOCOLS, open_timeout=2, max_size=None)
            break
        except OSError as err:
            if time.monotonic() > deadline:
                print(f"cannot connect to {args.url}: {err}", file=sys.stderr)
                return 1
            time.sleep(0.2)
    with ws:
        server_info = None
        channels = {}
        by_id = {}
        # serverInfo, then advertise (more advertise messages may follow).
        while server_info is None or not channels:
            frame = ws.recv(timeout=10)
            if isinstance(frame, bytes):
                continue
            message = json.loads(frame)
            if message.get("op") == "serverInfo":
                server_info = message
            elif message.get("op") == "advertise":
                for channel in message["channels"]:
                    channels[channel["topic"]] = channel
                    by_id[channel["id"]] = channel
        subscriptions = {}
        for i, topic in enumerate(args.topics, start=1):
            if topic in channels:
                subscriptions[i] = topic
        ws.send(
            json.dumps(
                {
                    "op": "subscribe",
                    "subscriptions": [
                        {"id": i, "channelId": channels[t]["id"]} for i, t in subscriptions.items()
                    ],
                }
            )
        )
        schemas = {t: json.loads(channels[t]["schema"]) for t in subscriptions.values()}
        received = {t: {"count": 0, "first_log_time": None, "last_log_time": None,
                        "mismatch": None, "last": None} for t in subscriptions.values()}
        end = time.monotonic() + args.seconds
        while time.monotonic() < end:
            try:
                frame = ws.recv(timeout=max(0.01, end - time.monotonic()))
            except TimeoutError:
                break
            if not isinstance(frame, bytes) or not frame or frame[0] != MESSAGE_DATA:
                continue
            subscription, log_time = struct.unpack_from("<IQ", frame, 1)
            topic = subscriptions.get(subscription)
            if topic is None:
                continue
            value = json.loads(frame[13:])
            entry = received[topic]
            entry["count"] += 1
            if entry["first_log_time"] is None:
                entry["first_log_time"] = log_time
            entry["last_log_time"] = log_time
            entry["last"] = value
            if entry["mismatch"] is None:
                entry["mismatch"] = schema_mismatch(schemas[topic], value)
    for entry in received.values():
        span = (entry["last_log_time"] or 0) - (entry["first_log_time"] or 0)
        entry["rate_hz"] = (entry["count"] - 1) / (span * 1e-9) if span > 0 else 0.0
    print(
        json.dumps(
            {
                "server": server_info.get("name") if server_info else None,
                "subprotocol": ws.subprotocol,
                "channels": {
                    t: {k: c.get(k) for k in ("id", "encoding", "schemaName", "schemaEncoding")}
                    for t, c in channels.items()
                },
                "received": received,
                "wall_time_ns": time.time_ns(),
            }
        )
    )
    bad = [t for t, e in received.items() if e["mismatch"]]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
