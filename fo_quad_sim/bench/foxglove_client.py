"""A small client of the Foxglove WebSocket protocol (``websockets``), for tests and benchmarks.

It is what a viewer does, without a viewer: connect (retrying until the server is up), read
the ``serverInfo`` and ``advertise`` operations, subscribe to the channels asked for, and
collect every message-data frame (opcode 1: subscription id, u32; log time, u64 ns;
payload) and time frame (opcode 2) until stopped.  It runs its own event loop in a thread.
"""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

__all__ = ["LiveClient", "Channel", "SUBPROTOCOL"]

#: What foxglove-sdk servers speak (the same operations as the older "foxglove.websocket.v1").
SUBPROTOCOL = "foxglove.sdk.v1"


@dataclass
class Channel:
    """A channel the server advertised."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: str


@dataclass
class LiveClient:
    """Collects what a Foxglove WebSocket server sends (see the module docstring).

    ``topics``: subscribe to these (all advertised channels when None).  ``keep``: keep the
    payloads (else only count them).
    """

    url: str
    topics: Optional[Sequence[str]] = None
    keep: bool = True
    connect_timeout: float = 60.0
    server_info: Dict = field(default_factory=dict)
    channels: Dict[int, Channel] = field(default_factory=dict)
    messages: List[Tuple[str, int, bytes]] = field(default_factory=list)
    counts: Dict[str, int] = field(default_factory=dict)
    times: List[int] = field(default_factory=list)
    error: Optional[BaseException] = None

    def __post_init__(self):
        self.connected = threading.Event()
        self.subscribed = threading.Event()
        self._stop = threading.Event()
        self._subs: Dict[int, str] = {}
        self._thread = threading.Thread(target=self._main, name="foxglove-client", daemon=True)

    def start(self) -> "LiveClient":
        """Start connecting (in the background)."""
        self._thread.start()
        return self

    def stop(self, timeout: float = 10.0) -> None:
        """Close the connection and wait for the thread."""
        self._stop.set()
        self._thread.join(timeout)

    def wait_closed(self, timeout: float) -> bool:
        """Wait until the server closed the connection (True) or ``timeout`` passed."""
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def _main(self) -> None:
        try:
            asyncio.run(self._run())
        except BaseException as exc:  # reported to the caller through .error
            self.error = exc

    async def _run(self) -> None:
        import websockets

        end = time.monotonic() + self.connect_timeout
        while True:
            try:
                ws = await websockets.connect(self.url, subprotocols=[SUBPROTOCOL], max_size=None)
                break
            except OSError:
                if time.monotonic() > end or self._stop.is_set():
                    raise
                await asyncio.sleep(0.02)
        self.connected.set()
        async with ws:
            next_id = 1
            while not self._stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except asyncio.TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return
                if isinstance(frame, str):
                    op = json.loads(frame)
                    if op.get("op") == "serverInfo":
                        self.server_info = op
                    elif op.get("op") == "advertise":
                        subs = []
                        for c in op["channels"]:
                            ch = Channel(c["id"], c["topic"], c["encoding"], c.get("schemaName", ""),
                                         c.get("schemaEncoding", ""), c.get("schema", ""))
                            self.channels[ch.id] = ch
                            if self.topics is None or ch.topic in self.topics:
                                self._subs[next_id] = ch.topic
                                subs.append({"id": next_id, "channelId": ch.id})
                                next_id += 1
                        if subs:
                            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                            self.subscribed.set()
                    continue
                if frame[0] == 1:
                    sub, ns = struct.unpack_from("<IQ", frame, 1)
                    topic = self._subs.get(sub, "?")
                    self.counts[topic] = self.counts.get(topic, 0) + 1
                    if self.keep:
                        self.messages.append((topic, ns, bytes(frame[13:])))
                elif frame[0] == 2:
                    self.times.append(struct.unpack_from("<Q", frame, 1)[0])
