"""Conversions between the core's arrays and ROS messages, exact both ways.

Functions that read messages use attribute access only, so they accept rclpy
messages and the dataclasses that :mod:`rosbags` deserializes alike; functions that
build messages take the message class (or instance) to fill, so this module imports
no ROS package itself.

Odometry (REP 103/105): ``pose`` is in the world frame (ENU, z up) with the
orientation the quaternion of the ZYX Euler angles (phi, theta, psi); ``twist`` is
in the child frame ``base_link``: linear = R^T v_world, angular = the body rates
``(p, q, r)`` of the Euler rates.  Converting back unwraps roll and yaw next to a
previous state so the angles stay continuous (the core's state is not wrapped).
"""

from __future__ import annotations

import struct
from typing import Any, Callable, Dict, Optional, Sequence

from fo_quad_msgs.codec import decode_state, encode_state, euler_to_quat, near, quat_to_euler
from fo_quad_msgs.reference import RefSample

__all__ = [
    "WORLD_FRAME", "BODY_FRAME", "ns_to_stamp", "stamp_to_ns", "ns_to_s",
    "state_to_odometry", "odometry_to_state", "fill_reference", "fill_segment", "reference_from_msg",
    "reference_from_values", "reference_points",
    "diagnostics_from_msg", "DiagnosticsReader",
]

WORLD_FRAME = "world"
BODY_FRAME = "base_link"


def ns_to_s(ns: int) -> float:
    """Seconds of an integer-nanosecond time (the one conversion every node uses)."""
    return ns / 1e9


def ns_to_stamp(ns: int, stamp: Any) -> Any:
    """Fill a builtin_interfaces/Time ``stamp`` from integer nanoseconds."""
    stamp.sec, stamp.nanosec = divmod(int(ns), 1_000_000_000)
    return stamp


def stamp_to_ns(stamp: Any) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def state_to_odometry(x: Sequence[float], ns: int, msg: Any) -> Any:
    """Fill a nav_msgs/Odometry ``msg`` from the 12-state at time ``ns``."""
    ns_to_stamp(ns, msg.header.stamp)
    if msg.child_frame_id != BODY_FRAME:
        msg.header.frame_id = WORLD_FRAME
        msg.child_frame_id = BODY_FRAME
    e = encode_state(x)
    p = msg.pose.pose
    p.position.x, p.position.y, p.position.z = e[0], e[1], e[2]
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = e[3], e[4], e[5], e[6]
    t = msg.twist.twist
    t.linear.x, t.linear.y, t.linear.z = e[7], e[8], e[9]
    t.angular.x, t.angular.y, t.angular.z = e[10], e[11], e[12]
    return msg


def odometry_to_state(msg: Any, prev: Optional[Sequence[float]] = None) -> list:
    """The 12-state of a nav_msgs/Odometry (inverse of :func:`state_to_odometry`)."""
    p = msg.pose.pose
    o = p.orientation
    t = msg.twist.twist
    return decode_state((p.position.x, p.position.y, p.position.z, o.x, o.y, o.z, o.w,
                         t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z), prev)


def fill_reference(ref: Any, ns: int, msg: Any, point_cls: Any, transform_cls: Any, twist_cls: Any) -> Any:
    """Fill a trajectory_msgs/MultiDOFJointTrajectory with one point: the sample ``ref``.

    transform = position and yaw; velocities[0] = (velocity, yaw rate);
    accelerations[0] = acceleration.  ``time_from_start`` is zero: the point holds
    at the header stamp.
    """
    return fill_segment((ref,), ns, 0, msg, point_cls, transform_cls, twist_cls)


def fill_segment(refs: Sequence[Any], ns: int, step_ns: int, msg: Any, point_cls: Any, transform_cls: Any,
                 twist_cls: Any) -> Any:
    """Fill a trajectory_msgs/MultiDOFJointTrajectory with a segment: point ``i`` is the sample
    ``refs[i]`` at the header stamp ``ns`` plus ``time_from_start`` = ``i * step_ns``.

    Each point as in :func:`fill_reference`.  A message that already holds ``len(refs)``
    points keeps them and has their values rewritten.
    """
    ns_to_stamp(ns, msg.header.stamp)
    if len(msg.points) != len(refs):   # first use: build the points; later calls rewrite their values
        msg.header.frame_id = WORLD_FRAME
        msg.joint_names = ["base_link"]
        pts = []
        for i in range(len(refs)):
            pt = point_cls()
            pt.transforms = [transform_cls()]
            pt.velocities = [twist_cls()]
            pt.accelerations = [twist_cls()]
            ns_to_stamp(i * int(step_ns), pt.time_from_start)
            pts.append(pt)
        msg.points = pts
    for pt, ref in zip(msg.points, refs):
        tf, vel, acc = pt.transforms[0], pt.velocities[0], pt.accelerations[0]
        tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in ref.pos)
        qx, qy, qz, qw = euler_to_quat(0.0, 0.0, ref.yaw)
        tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = qx, qy, qz, qw
        vel.linear.x, vel.linear.y, vel.linear.z = (float(v) for v in ref.vel)
        vel.angular.z = float(ref.yaw_rate)
        acc.linear.x, acc.linear.y, acc.linear.z = (float(v) for v in ref.acc)
    return msg


def _point_values(pt: Any) -> tuple:
    tf = pt.transforms[0]
    t, r = tf.translation, tf.rotation
    v = pt.velocities[0]
    a = pt.accelerations[0]
    return (t.x, t.y, t.z, r.x, r.y, r.z, r.w, v.linear.x, v.linear.y, v.linear.z,
            v.angular.z, a.linear.x, a.linear.y, a.linear.z)


def reference_points(msg: Any) -> list:
    """``[(ns, values), ...]``: every point of a reference message at its own time (header
    stamp plus ``time_from_start``) with its 14 numbers (see :func:`reference_from_values`).
    """
    t0 = stamp_to_ns(msg.header.stamp)
    return [(t0 + stamp_to_ns(pt.time_from_start), _point_values(pt)) for pt in msg.points]


def reference_from_msg(msg: Any, prev_yaw: Optional[float] = None):
    """The :class:`~fo_quad_msgs.reference.RefSample` carried by a reference message.

    Jerk is not carried (no law uses it across the graph) and comes back as zeros.
    """
    return reference_from_values(_point_values(msg.points[0]), prev_yaw)


def reference_from_values(v: Sequence[float], prev_yaw: Optional[float] = None):
    """The sample of a reference message's 14 numbers: translation, rotation (x, y, z, w),
    linear velocity, yaw rate, linear acceleration (the order the reference node writes).
    """
    yaw = near(quat_to_euler(v[3], v[4], v[5], v[6])[2], prev_yaw)
    return RefSample(pos=(v[0], v[1], v[2]), vel=(v[7], v[8], v[9]), acc=(v[11], v[12], v[13]),
                     jerk=(0.0, 0.0, 0.0), yaw=yaw, yaw_rate=v[10])


def diagnostics_from_msg(msg: Any) -> Dict[str, float]:
    """The labelled values of a diagnostics message."""
    return {d.label: float(v) for d, v in zip(msg.layout.dim, msg.data)}


class DiagnosticsReader:
    """The labelled values of one diagnostics stream's messages (serialized bytes), each as
    :func:`diagnostics_from_msg` reads it; ``deserialize(raw, msgtype)`` decodes one in full.

    A stream keeps one layout, so its messages share every byte before their data (labels,
    sizes, the data length); the doubles of ``data`` end the CDR buffer.  After one full
    decode, a message of the same size that starts with those bytes is read from its last
    ``8 n`` bytes.  Any other message is decoded in full (and its layout becomes the one to
    match).  Decoding the 50-60 labels of every message was most of the recorder's work and
    of ``analyze``'s time.
    """

    def __init__(self, deserialize: Callable[[bytes, str], Any]):
        self._deserialize = deserialize
        self._prefix: Optional[bytes] = None
        self._size = 0
        self._labels: list = []
        self._index: Dict[str, int] = {}
        self._values: Optional[struct.Struct] = None

    def _same_layout(self, raw: bytes) -> bool:
        return self._prefix is not None and len(raw) == self._size and raw.startswith(self._prefix)

    def _decode(self, raw: bytes, msgtype: str) -> Dict[str, float]:
        msg = self._deserialize(raw, msgtype)
        labels, n = [d.label for d in msg.layout.dim], len(msg.data)
        if n and len(labels) == n and len(raw) >= 8 * n + 4:
            self._prefix, self._size, self._labels = raw[:len(raw) - 8 * n], len(raw), labels
            self._index = {label: i for i, label in enumerate(labels)}   # (a repeated label: its last value)
            self._values = struct.Struct(("<" if raw[1] == 1 else ">") + f"{n}d")
        else:
            self._prefix = None
        return diagnostics_from_msg(msg)

    def __call__(self, raw: bytes, msgtype: str) -> Dict[str, float]:
        """Every labelled value of the message ``raw``."""
        if self._same_layout(raw):
            return dict(zip(self._labels, self._values.unpack_from(raw, len(self._prefix))))
        return self._decode(raw, msgtype)

    def value(self, raw: bytes, msgtype: str, label: str) -> Optional[float]:
        """The value labelled ``label`` of the message ``raw`` (None when it has none)."""
        if self._same_layout(raw):
            i = self._index.get(label)
            if i is None:
                return None
            return struct.unpack_from(self._values.format[0] + "d", raw, len(self._prefix) + 8 * i)[0]
        return self._decode(raw, msgtype).get(label)
