"""A Foxglove WebSocket client that subscribes to every channel of
`robodraw run JOB --live` and measures whether the live view keeps real
time: how late each /force message arrives behind the simulated time it
carries (relative to the first), and how much it received.

Used by live_pace.sh; run in a venv with `websockets` installed.
"""
import asyncio
import json
import struct
import sys
import time

import websockets


async def watch(url):
    topic = {}
    first = None
    count, size, worst = 0, 0, 0.0
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        while True:
            try:
                msg = await asyncio.wait_for(ws.recv(), 3.0 if first else 60.0)
            except (asyncio.TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(msg, str):
                v = json.loads(msg)
                if v.get("op") == "advertise":
                    subs = []
                    for c in v["channels"]:
                        sub = len(topic) + 1
                        topic[sub] = c["topic"]
                        subs.append({"id": sub, "channelId": c["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif msg[0] == 1:  # message data: op, subscription id, log time, payload
                count += 1
                size += len(msg)
                if topic.get(struct.unpack_from("<I", msg, 1)[0]) != "/force":
                    continue
                log_s = struct.unpack_from("<Q", msg, 5)[0] * 1e-9
                now = time.monotonic()
                first = first or (now, log_s)
                worst = max(worst, (now - first[0]) - (log_s - first[1]))
    if first is None:
        sys.exit("client: no /force message arrived")
    span = time.monotonic() - first[0]
    print(f"client: {count} messages, {size / 1e6:.1f} MB in {span:.1f} s wall; "
          f"/force arrived at most {worst * 1e3:.0f} ms behind real time")


asyncio.run(watch(sys.argv[1]))
