"""``fo-quad replay``: republish a recorded bag, as ``ros2 bag play`` does.

Messages go out serialized, exactly as recorded, on their recorded topics (``/clock``
included, so nodes with ``use_sim_time`` follow the recorded sim time), paced by the
recorded timestamps scaled by ``rate``.  Latched topics keep their transient-local QoS.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional, Sequence

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import String

from fo_quad_msgs.contract import TOPICS
from fo_quad_msgs.errors import GraphError
from fo_quad_msgs.ros.node import prepare_environment, release_context
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.types import msg_class
from fo_quad_msgs.errors import BagError
from fo_quad_sim.offline.bagread import open_reader, salvage
from fo_quad_sim.offline.derived import DERIVED

__all__ = ["replay"]


def _qos_class(conn) -> str:
    """The contract QoS class ``conn`` was recorded with: ``latched`` (transient-local, depth
    1), ``trajectory`` (transient-local, deeper: the reference's segments) or ``control``.
    """
    for q in getattr(conn.ext, "offered_qos_profiles", []) or []:
        if getattr(q.durability, "name", "") == "TRANSIENT_LOCAL":
            return "latched" if getattr(q, "depth", 1) <= 1 else "trajectory"
    return "control"


def _is(topic: str, name: str) -> bool:
    """``topic`` is the contract's ``name``, in the root or any namespace (``/uav1/status/plant``)."""
    return topic == name or topic.endswith("/" + name.lstrip("/"))


def _contract_qos_class(topic: str) -> str:
    """The contract's QoS class of ``topic``, as :func:`_qos_class` names it (for a bag without
    its metadata).
    """
    for spec in TOPICS:
        if _is(topic, spec.name) and spec.qos in ("latched", "trajectory"):
            return spec.qos
    return "control"


def _derived(topic: str) -> bool:
    """A topic the recorder derived for viewers (nobody on the graph subscribes to it)."""
    return any(_is(topic, name) for name in DERIVED)


def _damage(reader, conns) -> Optional[str]:
    """Read every selected message once (nothing kept): None if the bag reads whole, else why not."""
    try:
        for _ in reader.messages(connections=conns):
            pass
    except Exception as exc:  # the MCAP and zstd readers raise many types on damaged bytes
        return f"{type(exc).__name__}: {exc}"
    return None


def replay(bag: str | Path, *, rate: float = 1.0, topics: Optional[Sequence[str]] = None, loop: bool = False,
           wait_subscribers: int = 0, wait_timeout: float = 20.0, log=print) -> int:
    """Replay ``bag``; return the number of messages published.

    The bag is read through once before anything is published.  A damaged bag (bytes that do
    not decode) is not published part-way: its intact chunks, before and after the damage, are
    replayed instead, with a warning on ``log`` saying how many messages that is.  So is a bag
    without its metadata (a recorder killed before closing it): its complete chunks, with the
    QoS the contract gives each topic.

    ``wait_subscribers``: before starting, wait (up to ``wait_timeout`` s) until every
    publisher of a graph topic (not the recorder's derived ones, which only viewers read) has
    matched that many subscriptions and, when a fo_quad recorder is on the
    graph, until it reports its readers matched (``matched`` in its status: a reader that has
    not yet seen a writer loses that writer's first samples).
    """
    if not (1e-3 <= rate <= 1e3):
        raise BagError(f"--rate must be in [0.001, 1000] (a speed factor), got {rate!r}")
    if wait_subscribers < 0:
        raise BagError(f"--wait-for-subscribers must be >= 0, got {wait_subscribers!r}")
    path = Path(bag)
    reader, salvaged = None, None
    try:
        reader = open_reader(path)
    except BagError:
        unclosed = path.suffix == ".mcap" if path.is_file() else path.is_dir() and any(path.glob("*.mcap"))
        if not unclosed:
            raise
        # no (readable) metadata.yaml: a recorder killed before it closed the bag
        msgs, _des, warning = salvage(path, timed=True)
        salvaged = msgs
        log(f"replay: warning: {warning}")
    if reader is not None:
        channels = {c.topic: (c.msgtype, _qos_class(c)) for c in reader.connections}
    else:
        channels = {m[0]: (m[1], _contract_qos_class(m[0])) for m in salvaged}
    if topics:
        missing = sorted(set(topics) - set(channels))
        if missing:
            if reader is not None:
                reader.close()
            raise BagError(f"{path}: no topic(s) {missing} in the bag; it has {sorted(channels)}")
    wanted = set(topics) if topics else set(channels)
    channels = {t: v for t, v in channels.items() if t in wanted}
    missing_types = {}
    for topic, (msgtype, _qos) in list(channels.items()):
        try:
            msg_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            missing_types[topic] = msgtype
    if missing_types:
        if topics:
            raise BagError(f"--topics: the message type(s) of {sorted(missing_types)} are not installed here "
                           f"({sorted(set(missing_types.values()))}); install their ROS message packages")
        log(f"replay: warning: not replaying {sorted(missing_types)}: their message types "
            f"({', '.join(sorted(set(missing_types.values())))}) are not installed here")
        channels = {t: v for t, v in channels.items() if t not in missing_types}
        wanted -= set(missing_types)
    if reader is not None:
        conns = [c for c in reader.connections if c.topic in wanted]
        damage = _damage(reader, conns)
        if damage is not None:
            msgs, _des, warning = salvage(path, timed=True)
            salvaged = msgs
            log(f"replay: warning: bytes that do not decode ({damage[:200]}): {warning}")
    if salvaged is not None:
        salvaged = [(topic, ts, raw) for topic, _ty, ts, raw in salvaged if topic in wanted]
        log(f"replay: replaying the {len(salvaged)} messages of the selected topics found intact, "
            f"nothing from the missing or damaged part")
    prepare_environment()

    def messages():
        if salvaged is not None:
            return iter(salvaged)
        return ((c.topic, ts, raw) for c, ts, raw in reader.messages(connections=conns))

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fo_quad_replay", context=ctx)
    ex = None
    published = 0
    try:
        pubs = {}
        for topic, (msgtype, qos_class) in channels.items():
            qos = profile(qos_class)   # the contract's profiles, as recorded
            pubs[topic] = node.create_publisher(msg_class(msgtype), topic, qos)
        if wait_subscribers:
            import json

            rec = {}
            node.create_subscription(String, "status/recorder", lambda m: rec.update(json.loads(m.data)),
                                     profile("latched"))

            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            t_end = time.monotonic() + wait_timeout
            while time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.02)
                matched = all(p.get_subscription_count() >= wait_subscribers for t, p in pubs.items()
                              if not _derived(t))
                recorder_ok = (rec.get("matched") or rec.get("ready", True)) if node.count_publishers(
                    "status/recorder") else True
                if matched and recorder_ok and (rec or not node.count_publishers("status/recorder")):
                    break
            else:
                short = sorted(t for t, p in pubs.items()
                               if not _derived(t) and p.get_subscription_count() < wait_subscribers)
                what = (f"{len(short)} topic(s) still have fewer subscribers ({', '.join(short[:5])}"
                        f"{' ...' if len(short) > 5 else ''})" if short else "the recorder never reported ready")
                raise GraphError(f"--wait-for-subscribers {wait_subscribers}: after {wait_timeout:g} s {what}; "
                                 f"nothing replayed")
        while True:
            t_wall0, t_bag0 = None, None
            for topic, ts, raw in messages():
                if t_wall0 is None:
                    t_wall0, t_bag0 = time.monotonic(), ts
                delay = t_wall0 + (ts - t_bag0) / 1e9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pubs[topic].publish(bytes(raw))
                published += 1
            if not loop:
                break
            log(f"replay: looping {path}")
        # Give reliable readers a moment to take the last samples.
        for p in pubs.values():
            p.wait_for_all_acked(Duration(seconds=2.0))
    except KeyboardInterrupt:
        log("replay: interrupted")
    finally:
        if reader is not None:
            reader.close()
        release_context(ctx, ex, [node])
    return published
