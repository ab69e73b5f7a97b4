"""``fo-quad bench`` (e) and (f): a bag's odometry read as columns against decoded message by
message, and messages written to MCAP by the recorder's writer against rosbags' and the mcap
package's own.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any, Dict

__all__ = ["bench_bag_reading", "bench_bag_writing"]


def bench_bag_reading(n: int) -> Dict[str, Any]:
    """Time ``read_columns`` against rosbags' decode of each message, on ``n`` serialized
    Odometry messages of one layout (every number different), for the 15 numbers ``analyze``
    reads of each; both must give the same columns.
    """
    import numpy as np

    from fo_quad_sim.offline.rundata import ODOMETRY_FIELDS, STAMP_FIELDS
    from fo_quad_sim.offline.bagio import typestore
    from fo_quad_sim.offline.columns import get_path, read_columns, set_path

    ts = typestore()
    typ = "nav_msgs/msg/Odometry"
    T = ts.types
    v3 = lambda: T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)   # noqa: E731
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    msg = T[typ](header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
                                                 frame_id="world"),
                 child_frame_id="base_link",
                 pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                 twist=T["geometry_msgs/msg/TwistWithCovariance"](
                     twist=T["geometry_msgs/msg/Twist"](linear=v3(), angular=v3()), covariance=np.zeros(36)))
    paths = STAMP_FIELDS + ODOMETRY_FIELDS
    rng = np.random.default_rng(0)
    raws = []
    for k in range(n):
        for p, v in zip(ODOMETRY_FIELDS, rng.normal(size=len(ODOMETRY_FIELDS))):
            set_path(msg, p, float(v))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * 1_000_000, 1_000_000_000)
        raws.append(bytes(ts.serialize_cdr(msg, typ)))
    t0 = time.perf_counter()
    cols = read_columns(raws, typ, paths, ts)
    t_cols = time.perf_counter() - t0
    t0 = time.perf_counter()
    decoded = [[get_path(m, p) for p in paths] for m in (ts.deserialize_cdr(r, typ) for r in raws)]
    t_dec = time.perf_counter() - t0
    if not np.array_equal(np.column_stack([cols[p] for p in paths]), np.array(decoded, dtype=float)):
        raise RuntimeError("bench: the columns differ from the decoded messages")
    return {"messages": n, "columns_ms": round(t_cols * 1e3, 2), "decoded_ms": round(t_dec * 1e3, 2),
            "speedup": round(t_dec / t_cols, 1)}


def bench_bag_writing(n: int, size: int = 700) -> Dict[str, Any]:
    """Time writing ``n`` messages of ``size`` bytes (about an odometry's) to a zstd-chunked MCAP
    file three ways: the recorder's :class:`~fo_quad_sim.offline.bagwriter.BagWriter` (the
    ``mcap`` package's ``Writer`` and ``metadata.yaml``, a flush every 500 messages, as the
    recorder's every 0.5 s at 1 kHz), rosbags' own ``Writer.write``, and the bare ``mcap``
    ``Writer.add_message``.  Each is the wall time of the writes and the close, a message; the
    files must hold the same messages.
    """
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as RosbagsWriter

    from fo_quad_sim.offline.bagio import typestore
    from fo_quad_sim.offline.bagwriter import BagWriter

    data = os.urandom(size)
    stamps = [k * 1_000_000 for k in range(n)]

    def recorder_way(d: Path) -> float:
        w = BagWriter(d / "bag", "zstd")
        c = w.add_connection("/odom", "nav_msgs/msg/Odometry")
        write = w.write
        t0 = time.perf_counter()
        for k, t in enumerate(stamps):
            write(c, t, data)
            if k % 500 == 499:
                w.flush()
        w.close()
        return time.perf_counter() - t0

    def rosbags_way(d: Path) -> float:
        w = RosbagsWriter(d / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
        w.open()
        c = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=typestore(), serialization_format="cdr")
        t0 = time.perf_counter()
        for t in stamps:
            w.write(c, t, data)
        w.close()
        return time.perf_counter() - t0

    def mcap_way(d: Path) -> float:
        (d / "bag").mkdir()
        with open(d / "bag" / "bag.mcap", "wb") as fh:
            w = Writer(fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
            w.start(profile="ros2", library="fo_quad bench")
            cid = w.register_channel("/odom", "cdr", w.register_schema("nav_msgs/msg/Odometry", "ros2msg", b""))
            t0 = time.perf_counter()
            for t in stamps:
                w.add_message(cid, t, data, t)
            w.finish()
            return time.perf_counter() - t0

    ways = (("recorder", recorder_way), ("rosbags", rosbags_way), ("mcap", mcap_way))
    times = {}
    for key, run in (("warm-up", recorder_way),) + ways:   # the first warms the imports and the compressor
        with tempfile.TemporaryDirectory(prefix="fo_quad_bench_w_") as tmp:
            d = Path(tmp)
            secs = run(d)
            (path,) = (d / "bag").glob("*.mcap")
            with open(path, "rb") as fh:
                got = sum(1 for _s, _c, m in make_reader(fh).iter_messages() if m.data == data)
        if got != n:
            raise RuntimeError(f"bench: the {key} writer's file holds {got} of {n} messages")
        times[key] = secs / n * 1e6
    return {"messages": n, "message_bytes": size, "recorder_us": round(times["recorder"], 2),
            "rosbags_us": round(times["rosbags"], 2), "mcap_us": round(times["mcap"], 2),
            "recorder_over_mcap": round(times["recorder"] / times["mcap"], 2)}
