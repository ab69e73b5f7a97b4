"""Live view: the graph's topics served over the Foxglove WebSocket protocol (``foxglove-sdk``).

A :class:`LiveView` is a WebSocket server (bound to 127.0.0.1 unless told otherwise) with one
channel per topic, each with its ROS 2 schema (``ros2msg``, the same text the bag carries)
and its messages as the CDR bytes that travelled on the graph, so the Foxglove app (or
Lichtblick) decodes them as it decodes a ROS 2 bag.  The server also broadcasts the
simulated time, so a viewer's clock follows the run, not the wall.

Latched topics (the scenario, the statuses, the reference path and markers) are sent again
whenever a client subscribes to them: a viewer that connects mid-run still gets them.

The recorder hosts one when its ``foxglove_port`` is set (``fo-quad run --foxglove``: the
recorder already receives every message, so live viewing costs no extra DDS traffic); the
``foxglove`` node hosts one for a graph started by hand.  Nothing here imports rclpy.
"""

from __future__ import annotations

import threading
import time
from typing import Dict, Set

from fo_quad_msgs.errors import ConfigError

__all__ = ["LiveView", "check_port", "DEFAULT_PORT"]

#: The Foxglove app's default port for a "Foxglove WebSocket" connection.
DEFAULT_PORT = 8765

#: How long :meth:`LiveView.close` lets the server send what it queued for its clients
#: (counted from the last message logged to one) before stopping it: the server drops its
#: clients' queues on stop, and on a loaded machine a client can be hundreds of odometry
#: messages behind at the end of a run.  Only a run with a client connected waits.
CLOSE_LINGER_S = 3.0

#: Messages the server holds for each client before it drops the oldest (foxglove-sdk's
#: default is 1024, about 80 steps of the graph at 1 kHz): a client connected for a whole run
#: on a loaded machine lost 4 steps of odometry in a row mid-run, twice in two runs, with the
#: default.  16 384 messages are about 1.3 s of the graph, some 10 MB at the most.
BACKLOG_MESSAGES = 1 << 14


def check_port(port: int, what: str = "foxglove port") -> int:
    """``port`` as an int in 0..65535 (0: any free port), else :class:`ConfigError`."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError(f"{what} must be an integer in 0..65535 (0: any free port), got {port!r}")
    return port


class LiveView:
    """A Foxglove WebSocket server fed with raw CDR messages (see the module docstring).

    ``typestore`` (rosbags) gives each type's message definition.  Raises
    :class:`ConfigError` when the port cannot be bound (in use) or foxglove-sdk is missing.
    """

    def __init__(self, typestore, *, host: str = "127.0.0.1", port: int = DEFAULT_PORT,
                 name: str = "fo_quad"):
        check_port(port)
        try:
            import foxglove
            from foxglove.websocket import Capability, ServerListener
        except ImportError as exc:  # pragma: no cover - a dependency of the package
            raise ConfigError(f"the live view needs foxglove-sdk (pip install foxglove-sdk): {exc}") from exc
        self._fg = foxglove
        self._ts = typestore
        self._ctx = foxglove.Context()
        self._channels: Dict[str, object] = {}
        self._latched: Dict[str, tuple] = {}     # topic -> (log time, bytes) of its last message
        self._topic_of: Dict[int, str] = {}      # channel id -> topic
        self._resend: Set[int] = set()           # channel ids a client subscribed to since the last flush
        self._lock = threading.Lock()
        self.subscribed = 0
        self._last_sent = None                   # monotonic time of the last message a client was sent
        view = self

        class _Listener(ServerListener):
            def on_subscribe(self, client, channel):  # a server thread: note it, send from the node's timer
                with view._lock:
                    view._resend.add(channel.id)
                    view.subscribed += 1

        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self._ctx,
                                                capabilities=[Capability.Time], server_listener=_Listener(),
                                                message_backlog_size=BACKLOG_MESSAGES)
        except RuntimeError as exc:
            raise ConfigError(f"live view: cannot serve on {host}:{port}: {exc}") from exc
        self.host, self.port = host, int(self.server.port)
        self.url = f"ws://{host}:{self.port}"

    def add_topic(self, topic: str, typ: str, *, latched: bool = False) -> None:
        """Advertise ``topic`` (fully resolved name) with ROS 2 type ``typ``."""
        if topic in self._channels:
            return
        text, _md5 = self._ts.generate_msgdef(typ, ros_version=2)
        schema = self._fg.Schema(name=typ, encoding="ros2msg", data=text.encode())
        ch = self._fg.Channel(topic, schema=schema, message_encoding="cdr", context=self._ctx)
        self._channels[topic] = ch
        self._topic_of[ch.id()] = topic
        if latched:
            self._latched[topic] = ()

    def log(self, topic: str, ns: int, raw: bytes) -> None:
        """Send one message (CDR bytes) stamped ``ns`` [simulated ns] to the subscribed clients."""
        ch = self._channels.get(topic)
        if ch is None:
            return
        if topic in self._latched:
            self._latched[topic] = (ns, raw)
        if ch.has_sinks():
            ch.log(raw, log_time=int(ns))
            self._last_sent = time.monotonic()

    def tick(self, ns: int) -> None:
        """Broadcast the simulated time ``ns`` and resend latched messages to new subscribers."""
        with self._lock:
            pending, self._resend = self._resend, set()
        for cid in pending:
            topic = self._topic_of.get(cid)
            last = self._latched.get(topic) if topic else None
            if last:
                self._channels[topic].log(last[1], log_time=int(last[0]))
        if self.server is not None:
            self.server.broadcast_time(int(ns))

    def close(self, linger: float = CLOSE_LINGER_S) -> None:
        """Stop the server (clients see the connection close); safe to call twice.

        When a client was sent messages, the server first gets until ``linger`` seconds after
        the last of them to deliver what it still holds for its clients (the server has no
        flush: its stop drops those queues).
        """
        srv, self.server = getattr(self, "server", None), None
        if srv is not None:
            if self._last_sent is not None:
                time.sleep(max(0.0, self._last_sent + linger - time.monotonic()))
            srv.stop()
