"""A Foxglove WebSocket client that subscribes to every channel the live view advertises
and counts what arrives: the load a connected Foxglove app puts on the live server.

    python -m hexapod_tools.live_client --port 8765 --seconds 20

Prints one JSON line: ``{"connected": bool, "channels": [topic, ...], "messages": {topic: n},
"bytes": n, "seconds": s}``. Used by ``scripts/bench.sh graph`` for the run with the views on.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import struct
import sys
import time

__all__ = ["watch", "main"]

# The SDK (0.30) speaks the protocol as foxglove.sdk.v1; foxglove.websocket.v1 is its older name.
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")


async def watch(port: int, seconds: float, connect_timeout_s: float = 30.0, host: str = "127.0.0.1") -> dict:
    """Connect to ``ws://host:port``, subscribe to each advertised channel, count messages.

    Parameters
    ----------
    port : int
        The live server's TCP port.
    seconds : float
        How long to receive, from the connection (s).
    connect_timeout_s : float
        How long to keep retrying the connection while the server starts (s).

    Returns
    -------
    dict
        ``connected``, ``channels`` (topics advertised), ``messages`` (topic -> count of
        binary message frames), ``bytes`` (their total size) and ``seconds`` received.
    """
    import websockets

    deadline = time.monotonic() + connect_timeout_s
    while True:
        try:
            ws = await websockets.connect(f"ws://{host}:{port}", subprotocols=list(SUBPROTOCOLS), max_size=None)
            break
        except (OSError, websockets.exceptions.InvalidHandshake):
            if time.monotonic() > deadline:
                return {"connected": False, "channels": [], "messages": {}, "bytes": 0, "seconds": 0.0}
            await asyncio.sleep(0.2)
    topics: dict[int, str] = {}        # subscription id -> topic
    counts: dict[str, int] = {}
    n_bytes = 0
    t0 = time.monotonic()
    async with ws:
        while (left := t0 + seconds - time.monotonic()) > 0:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=left)
            except asyncio.TimeoutError:
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg.get("op") == "advertise":
                    subs = []
                    for ch in msg["channels"]:
                        sub_id = len(topics) + 1
                        topics[sub_id] = ch["topic"]
                        subs.append({"id": sub_id, "channelId": ch["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            if frame and frame[0] == 0x01:      # message data: opcode, subscription id, log time, payload
                (sub_id,) = struct.unpack_from("<I", frame, 1)
                topic = topics.get(sub_id, f"subscription {sub_id}")
                counts[topic] = counts.get(topic, 0) + 1
                n_bytes += len(frame)
    return {"connected": True, "channels": sorted(set(topics.values())), "messages": counts, "bytes": n_bytes,
            "seconds": round(time.monotonic() - t0, 3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="live_client", description=__doc__.split("\n\n")[0])
    ap.add_argument("--port", type=int, default=8765)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--connect-timeout", type=float, default=30.0)
    args = ap.parse_args(argv)
    result = asyncio.run(watch(args.port, args.seconds, args.connect_timeout))
    print(json.dumps(result), flush=True)
    return 0 if result["connected"] else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
