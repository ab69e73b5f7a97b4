"""Per-step messages published as bytes from a template serialized once.

Handing rclpy a Python message costs a conversion of every field to C and then the CDR
serialization, every step: for an Odometry (two 36-double covariances, nested messages) that
was the largest share of the plant's time.  The messages a node sends each step keep their
shape for the whole run (same frame ids, same one-point trajectory), and only a few numbers
change.  :class:`RawTemplate` serializes the message once, finds where each of those numbers
sits in the bytes, and from then on writes the numbers into a copy of the template; the node
publishes the bytes (rclpy's raw publish).  Subscribers and bags get the same message.
"""

from __future__ import annotations

import math
import re
import struct
from typing import Any, List, Sequence, Tuple

from rclpy.serialization import deserialize_message, serialize_message

__all__ = ["RawTemplate"]

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")


def _resolve(msg: Any, path: str) -> Tuple[Any, str]:
    """The object holding the last attribute of ``path`` (``a.b[0].c``), and that attribute."""
    parts = path.split(".")
    obj = msg
    for part in parts[:-1]:
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise ValueError(f"bad field path {path!r}")
        obj = getattr(obj, m.group(1))
        if m.group(2) is not None:
            obj = obj[int(m.group(2))]
    if _TOKEN.fullmatch(parts[-1]) is None or "[" in parts[-1]:
        raise ValueError(f"bad field path {path!r}")
    return obj, parts[-1]


def _get(msg: Any, path: str) -> Any:
    obj, name = _resolve(msg, path)
    return getattr(obj, name)


def _set(msg: Any, path: str, value: Any) -> None:
    obj, name = _resolve(msg, path)
    setattr(obj, name, value)


class RawTemplate:
    """The serialized ``msg`` with the fields named by ``paths`` rewritable in place.

    ``msg`` is a filled message (its shape: strings, sequence lengths; the fields not in
    ``paths`` keep its values in every message) of the type the publisher has; each path
    names a float64, int32 or uint32 field (``header.stamp.sec``,
    ``points[0].transforms[0].translation.x``).  :meth:`pack` takes one value per path, in
    order, and returns the message's bytes.
    """

    def __init__(self, msg: Any, paths: Sequence[str]):  # noqa: D107
        self.msg_type = type(msg)
        msg = deserialize_message(serialize_message(msg), self.msg_type)   # a copy: the caller's stays as is
        self.paths = tuple(paths)
        kinds = []
        for p in self.paths:
            v = _get(msg, p)
            if isinstance(v, float):
                kinds.append("d")
            elif isinstance(v, int) and p.endswith("nanosec"):
                kinds.append("I")
            elif isinstance(v, int):
                kinds.append("i")
            else:
                raise TypeError(f"{p}: only float64, int32 and uint32 fields can be templated")
        self._kinds = kinds
        for attempt in range(20):
            sentinels = self._sentinels(attempt)
            for p, s in zip(self.paths, sentinels):
                _set(msg, p, s)
            raw = bytes(serialize_message(msg))
            if raw[:2] != b"\x00\x01":
                raise RuntimeError("RawTemplate expects little-endian CDR")
            offsets = []
            for k, s in zip(kinds, sentinels):
                pat = struct.pack("<" + k, s)
                if raw.count(pat) != 1:
                    break
                offsets.append(raw.index(pat))
            else:
                break
        else:  # pragma: no cover - 20 random draws all colliding
            raise RuntimeError(f"RawTemplate: could not locate the fields of {self.msg_type.__name__}")
        self._raw = raw
        self._slots: List[Tuple[int, struct.Struct]] = [(o, struct.Struct("<" + k)) for o, k in zip(offsets, kinds)]
        # the check: every field reads back from the bytes where it was written
        back = deserialize_message(self.pack(sentinels), self.msg_type)
        for p, s in zip(self.paths, sentinels):
            if _get(back, p) != s:
                raise RuntimeError(f"RawTemplate: {p} does not read back")

    def _sentinels(self, attempt: int) -> list:
        import random

        rng = random.Random(7919 * (attempt + 1))
        out = []
        for k in self._kinds:
            if k == "d":
                while True:
                    v = struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0]
                    if math.isfinite(v) and v not in out:
                        break
            elif k == "I":
                v = rng.randrange(1 << 20, 999_999_999)
            else:
                v = rng.randrange(1 << 20, (1 << 31) - 1)
            out.append(v)
        return out

    def pack(self, values: Sequence[Any]) -> bytes:
        """The message's bytes with ``values`` (one per path) written in."""
        buf = bytearray(self._raw)
        for (off, st), v in zip(self._slots, values):
            st.pack_into(buf, off, v)
        return bytes(buf)


# --- the graph's per-step messages -------------------------------------------------------

_STAMP = ("header.stamp.sec", "header.stamp.nanosec")
_XYZ = ("x", "y", "z")


def odometry_packer():
    """``pack(ns, x)``: the plant's nav_msgs/Odometry of the 12-state ``x`` at ``ns``, as bytes
    (the same message :func:`~fo_quad_msgs.convert.state_to_odometry` fills).
    """
    from nav_msgs.msg import Odometry

    from fo_quad_msgs.codec import encode_state
    from fo_quad_msgs.convert import state_to_odometry

    paths = (_STAMP + tuple(f"pose.pose.position.{a}" for a in _XYZ)
             + tuple(f"pose.pose.orientation.{a}" for a in "xyzw")
             + tuple(f"twist.twist.linear.{a}" for a in _XYZ) + tuple(f"twist.twist.angular.{a}" for a in _XYZ))
    tpl = RawTemplate(state_to_odometry([0.0] * 12, 0, Odometry()), paths)

    def pack(ns: int, x: Sequence[float]) -> bytes:
        return tpl.pack(divmod(int(ns), 1_000_000_000) + encode_state(x))
    pack.template = tpl
    return pack


def clock_packer():
    """``pack(ns)``: a rosgraph_msgs/Clock of ``ns``, as bytes."""
    from rosgraph_msgs.msg import Clock

    tpl = RawTemplate(Clock(), ("clock.sec", "clock.nanosec"))

    def pack(ns: int) -> bytes:
        return tpl.pack(divmod(int(ns), 1_000_000_000))
    pack.template = tpl
    return pack


def stamped_packer(msg: Any, fields_: Sequence[str]):
    """``pack(ns, values)``: ``msg`` (a filled message with a ``header``: its frame id is kept)
    stamped ``ns`` with ``values`` written into ``fields_``, as bytes.
    """
    tpl = RawTemplate(msg, _STAMP + tuple(fields_))

    def pack(ns: int, values: Sequence[float]) -> bytes:
        return tpl.pack(divmod(int(ns), 1_000_000_000) + tuple(values))
    pack.template = tpl
    return pack


def reference_packer():
    """``pack(ns, ref)``: the reference node's trajectory_msgs/MultiDOFJointTrajectory of the
    sample ``ref`` at ``ns``, as bytes (the message :func:`~fo_quad_msgs.convert.fill_reference`
    fills).
    """
    from geometry_msgs.msg import Transform, Twist
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    from fo_quad_msgs.codec import euler_to_quat
    from fo_quad_msgs.convert import fill_reference
    from fo_quad_msgs.reference import RefSample

    zero = RefSample(pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), jerk=(0.0, 0.0, 0.0), yaw=0.0)
    msg = fill_reference(zero, 0, MultiDOFJointTrajectory(), MultiDOFJointTrajectoryPoint, Transform, Twist)
    pt = "points[0]"
    paths = (tuple(f"{pt}.transforms[0].translation.{a}" for a in _XYZ)
             + tuple(f"{pt}.transforms[0].rotation.{a}" for a in "xyzw")
             + tuple(f"{pt}.velocities[0].linear.{a}" for a in _XYZ) + (f"{pt}.velocities[0].angular.z",)
             + tuple(f"{pt}.accelerations[0].linear.{a}" for a in _XYZ))
    pack_ = stamped_packer(msg, paths)

    def pack(ns: int, ref) -> bytes:
        return pack_(ns, tuple(ref.pos) + euler_to_quat(0.0, 0.0, ref.yaw) + tuple(ref.vel) + (ref.yaw_rate,)
                     + tuple(ref.acc))
    pack.template = pack_.template
    return pack
