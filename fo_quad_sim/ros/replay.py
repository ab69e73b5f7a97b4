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

from fo_quad_msgs.errors import GraphError
from fo_quad_msgs.ros.node import prepare_environment
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.types import msg_class
from fo_quad_sim.offline.analysis import BagError, _open_reader

__all__ = ["replay"]


def replay(bag: str | Path, *, rate: float = 1.0, topics: Optional[Sequence[str]] = None, loop: bool = False,
           wait_subscribers: int = 0, wait_timeout: float = 20.0, log=print) -> int:
    """Replay ``bag``; return the number of messages published.

    ``wait_subscribers``: before starting, wait (up to ``wait_timeout`` s) until every
    publisher has matched that many subscriptions and, when a fo_quad recorder is on the
    graph, until it reports its readers matched (``matched`` in its status: a reader that has
    not yet seen a writer loses that writer's first samples).
    """
    if not (1e-3 <= rate <= 1e3):
        raise BagError(f"--rate must be in [0.001, 1000] (a speed factor), got {rate!r}")
    if wait_subscribers < 0:
        raise BagError(f"--wait-for-subscribers must be >= 0, got {wait_subscribers!r}")
    path = Path(bag)
    reader = _open_reader(path)
    prepare_environment()

    conns = [c for c in reader.connections if not topics or c.topic in topics]
    if topics:
        missing = sorted(set(topics) - {c.topic for c in conns})
        if missing:
            have = sorted({c.topic for c in reader.connections})
            reader.close()
            raise BagError(f"{path}: no topic(s) {missing} in the bag; it has {have}")
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fo_quad_replay", context=ctx)
    published = 0
    try:
        pubs = {}
        for c in conns:
            latched = any(getattr(q.durability, "name", "") == "TRANSIENT_LOCAL"
                          for q in getattr(c.ext, "offered_qos_profiles", []) or [])
            qos = profile("latched" if latched else "control")   # the contract's profiles, as recorded
            pubs[c.id] = node.create_publisher(msg_class(c.msgtype), c.topic, qos)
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
                matched = all(p.get_subscription_count() >= wait_subscribers for p in pubs.values())
                recorder_ok = (rec.get("matched") or rec.get("ready", True)) if node.count_publishers(
                    "status/recorder") else True
                if matched and recorder_ok and (rec or not node.count_publishers("status/recorder")):
                    break
            else:
                short = sorted(c.topic for c in conns if pubs[c.id].get_subscription_count() < wait_subscribers)
                what = (f"{len(short)} topic(s) still have fewer subscribers ({', '.join(short[:5])}"
                        f"{' ...' if len(short) > 5 else ''})" if short else "the recorder never reported ready")
                raise GraphError(f"--wait-for-subscribers {wait_subscribers}: after {wait_timeout:g} s {what}; "
                                 f"nothing replayed")
        while True:
            t_wall0, t_bag0 = None, None
            for conn, ts, raw in reader.messages(connections=conns):
                if t_wall0 is None:
                    t_wall0, t_bag0 = time.monotonic(), ts
                delay = t_wall0 + (ts - t_bag0) / 1e9 / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pubs[conn.id].publish(bytes(raw))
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
        reader.close()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    return published
