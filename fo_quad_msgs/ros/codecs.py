"""The graph's per-step messages as raw bytes: packers and readers of the odometry, clock,
commands, attitude setpoint, reference and its segments, each on a :class:`RawTemplate` or
:class:`RawReader` of :mod:`fo_quad_msgs.ros.raw`.
"""

from __future__ import annotations

from typing import Any, Sequence

from rclpy.serialization import deserialize_message, serialize_message

from fo_quad_msgs.ros.raw import RawReader, RawTemplate

__all__ = ["odometry_packer", "odometry_reader", "clock_packer", "stamped_packer", "stamped_reader",
           "reference_packer", "reference_reader", "segment_packer", "segment_reader", "thrust_codec",
           "torque_codec", "attitude_codec", "POINT_VALUES"]


_STAMP = ("header.stamp.sec", "header.stamp.nanosec")
_XYZ = ("x", "y", "z")


def _odometry():
    from nav_msgs.msg import Odometry

    from fo_quad_msgs.convert import state_to_odometry

    paths = (_STAMP + tuple(f"pose.pose.position.{a}" for a in _XYZ)
             + tuple(f"pose.pose.orientation.{a}" for a in "xyzw")
             + tuple(f"twist.twist.linear.{a}" for a in _XYZ) + tuple(f"twist.twist.angular.{a}" for a in _XYZ))
    return state_to_odometry([0.0] * 12, 0, Odometry()), paths


def _ns(sec: int, nanosec: int) -> int:
    return sec * 1_000_000_000 + nanosec


def odometry_packer():
    """``pack(ns, x)``: the plant's nav_msgs/Odometry of the 12-state ``x`` at ``ns``, as bytes
    (the same message :func:`~fo_quad_msgs.convert.state_to_odometry` fills).
    """
    from fo_quad_msgs.codec import encode_state

    tpl = RawTemplate(*_odometry())

    def pack(ns: int, x: Sequence[float]) -> bytes:
        return tpl.pack(divmod(int(ns), 1_000_000_000) + encode_state(x))
    pack.template = tpl
    return pack


def odometry_reader():
    """``read(raw) -> (ns, e)``: the stamp and the 13 encoded-state numbers (position,
    orientation quaternion x y z w, body linear and angular velocity) of a serialized
    nav_msgs/Odometry; :func:`~fo_quad_msgs.codec.decode_state` turns ``e`` into the 12-state.
    """
    msg, paths = _odometry()
    return stamped_reader(msg, paths[len(_STAMP):])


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


def stamped_reader(msg: Any, fields_: Sequence[str]):
    """``read(raw) -> (ns, values)``: the stamp and ``fields_`` of a serialized message shaped
    like ``msg`` (the mirror of :func:`stamped_packer`; any other shape is deserialized).
    """
    rd = RawReader(msg, _STAMP + tuple(fields_))

    def read(raw: bytes):
        v = rd.read(raw)
        return _ns(v[0], v[1]), v[2:]
    read.reader = rd
    return read


class _Codec:
    """A per-step command message: its template message and fields, as packer and reader."""

    def __init__(self, make, fields_: Sequence[str]):
        self._make, self.fields = make, tuple(fields_)

    def packer(self):
        """:func:`stamped_packer` of the message."""
        return stamped_packer(self._make(), self.fields)

    def reader(self):
        """:func:`stamped_reader` of the message."""
        return stamped_reader(self._make(), self.fields)


def _stamped(type_name: str, frame: str):
    """A maker of an empty geometry_msgs message ``type_name`` with ``header.frame_id`` = ``frame``."""
    def make():
        import geometry_msgs.msg

        m = getattr(geometry_msgs.msg, type_name)()
        m.header.frame_id = frame
        return m
    return make


#: ``cmd/thrust``: geometry_msgs/WrenchStamped in the body frame, u1 in ``wrench.force.z``.
thrust_codec = _Codec(_stamped("WrenchStamped", "base_link"), ("wrench.force.z",))
#: ``cmd/torque``: geometry_msgs/WrenchStamped in the body frame, u2..u4 in ``wrench.torque``.
torque_codec = _Codec(_stamped("WrenchStamped", "base_link"), ("wrench.torque.x", "wrench.torque.y", "wrench.torque.z"))
#: ``cmd/attitude``: geometry_msgs/Vector3Stamped (roll, pitch, yaw setpoint) in the world frame.
attitude_codec = _Codec(_stamped("Vector3Stamped", "world"), ("vector.x", "vector.y", "vector.z"))


_POINT = (tuple(f"transforms[0].translation.{a}" for a in _XYZ)
          + tuple(f"transforms[0].rotation.{a}" for a in "xyzw")
          + tuple(f"velocities[0].linear.{a}" for a in _XYZ) + ("velocities[0].angular.z",)
          + tuple(f"accelerations[0].linear.{a}" for a in _XYZ))
#: Numbers of one reference point (:func:`~fo_quad_msgs.convert.reference_from_values`).
POINT_VALUES = len(_POINT)


def _segment(points: int, step_ns: int):
    from geometry_msgs.msg import Transform, Twist
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    from fo_quad_msgs.convert import fill_segment
    from fo_quad_msgs.reference import RefSample

    if points < 1:
        raise ValueError(f"a reference segment holds at least one point, got {points}")
    zero = RefSample(pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), jerk=(0.0, 0.0, 0.0), yaw=0.0)
    msg = fill_segment((zero,) * points, 0, step_ns, MultiDOFJointTrajectory(), MultiDOFJointTrajectoryPoint,
                       Transform, Twist)
    paths = tuple(f"points[{i}].{f}" for i in range(points) for f in _POINT)
    return msg, paths


def _reference():
    return _segment(1, 0)


def _ref_values(ref) -> tuple:
    from fo_quad_msgs.codec import euler_to_quat

    return (tuple(ref.pos) + euler_to_quat(0.0, 0.0, ref.yaw) + tuple(ref.vel) + (ref.yaw_rate,)
            + tuple(ref.acc))


def reference_packer():
    """``pack(ns, ref)``: the reference node's trajectory_msgs/MultiDOFJointTrajectory of the
    sample ``ref`` at ``ns``, as bytes (the message :func:`~fo_quad_msgs.convert.fill_reference`
    fills).
    """
    pack_ = stamped_packer(*_reference())

    def pack(ns: int, ref) -> bytes:
        return pack_(ns, _ref_values(ref))
    pack.template = pack_.template
    return pack


def reference_reader():
    """``read(raw) -> (ns, values)``: the stamp and the 14 numbers of the first point of a
    serialized reference message (translation, rotation x y z w, linear velocity, yaw rate,
    linear acceleration); :func:`~fo_quad_msgs.convert.reference_from_values` makes the sample.
    """
    return stamped_reader(*_reference())


def segment_packer(points: int, step_ns: int):
    """``pack(ns, refs)``: a reference segment of ``points`` samples ``refs`` (point ``i`` at
    ``ns + i * step_ns``) as the bytes of the message
    :func:`~fo_quad_msgs.convert.fill_segment` fills.  A segment of another length (the run's
    last, say) is built as a message and serialized.
    """
    pack_ = stamped_packer(*_segment(points, step_ns))

    def pack(ns: int, refs: Sequence[Any]) -> bytes:
        if len(refs) != points:
            from geometry_msgs.msg import Transform, Twist
            from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

            from fo_quad_msgs.convert import fill_segment

            return bytes(serialize_message(fill_segment(refs, ns, step_ns, MultiDOFJointTrajectory(),
                                                        MultiDOFJointTrajectoryPoint, Transform, Twist)))
        vals: tuple = ()
        for r in refs:
            vals += _ref_values(r)
        return pack_(ns, vals)
    pack.template = pack_.template
    return pack


def segment_reader(points: int, step_ns: int):
    """``read(raw) -> [(ns, values), ...]``: every point of a serialized reference message at
    its own time (stamp plus ``time_from_start``) with its 14 numbers.  A message shaped like
    :func:`segment_packer`'s (``points`` points ``step_ns`` apart) is unpacked from its bytes,
    any other (one point per message, another length) deserialized.
    """
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from fo_quad_msgs.convert import reference_points

    msg, paths = _segment(points, step_ns)
    rd = RawReader(msg, _STAMP + paths)
    n = POINT_VALUES
    offsets = tuple(i * int(step_ns) for i in range(points))

    def read(raw: bytes) -> list:
        if rd.has_shape(raw):
            v = rd.read(raw)
            t0 = _ns(v[0], v[1])
            return [(t0 + off, v[2 + i * n:2 + (i + 1) * n]) for i, off in enumerate(offsets)]
        return reference_points(deserialize_message(raw, MultiDOFJointTrajectory))
    read.reader = rd
    return read
