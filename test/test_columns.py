"""Columns of a bag's per-step streams read from their bytes (fo_quad_sim/offline/columns.py)
against rosbags' full decode of every message, and the analysis's diagnostics columns."""

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from fo_quad_sim.offline import columns
from fo_quad_sim.offline.rundata import _diagnostics_columns
from fo_quad_sim.offline.columns import get_path, read_columns

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types
ODOM = "nav_msgs/msg/Odometry"
TRAJ = "trajectory_msgs/msg/MultiDOFJointTrajectory"
ODOM_PATHS = ("header.stamp.sec", "header.stamp.nanosec", "pose.pose.position.x", "pose.pose.position.z",
              "pose.pose.orientation.w", "twist.twist.linear.y", "twist.twist.angular.z",
              "pose.covariance.35")
TRAJ_PATHS = ("header.stamp.sec", "header.stamp.nanosec", "points.0.transforms.0.translation.x",
              "points.0.transforms.0.rotation.z", "points.0.accelerations.0.linear.z")


def _values(rng, n):
    """Numbers of every kind a run can hold: tiny, huge, negative, zero, NaN, infinities."""
    v = rng.normal(size=n) * 10.0 ** rng.integers(-12, 12, size=n)
    v[rng.random(n) < 0.05] = 0.0
    v[rng.random(n) < 0.02] = np.nan
    v[rng.random(n) < 0.02] = -np.inf
    return v


def _odometry(rng, sec, frame="world", child="base_link", little=True):
    stamp = T["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=int(rng.integers(0, 10**9)))
    h = T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)
    v = _values(rng, 13 + 72)
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=v[2]),
                                       orientation=Q(x=v[3], y=v[4], z=v[5], w=v[6]))
    twist = T["geometry_msgs/msg/Twist"](linear=V3(x=v[7], y=v[8], z=v[9]), angular=V3(x=v[10], y=v[11], z=v[12]))
    msg = T[ODOM](header=h, child_frame_id=child,
                  pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=v[13:49].copy()),
                  twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=v[49:85].copy()))
    return bytes(TS.serialize_cdr(msg, ODOM, little_endian=little))


def _trajectory(rng, sec, points=1, transforms=1, velocities=1):
    V3 = T["geometry_msgs/msg/Vector3"]

    def twist():
        a = _values(rng, 6)
        return T["geometry_msgs/msg/Twist"](linear=V3(x=a[0], y=a[1], z=a[2]), angular=V3(x=a[3], y=a[4], z=a[5]))

    pts = []
    for _ in range(points):
        a = _values(rng, 7)
        rot = T["geometry_msgs/msg/Quaternion"](x=a[3], y=a[4], z=a[5], w=a[6])
        tf = T["geometry_msgs/msg/Transform"](translation=V3(x=a[0], y=a[1], z=a[2]), rotation=rot)
        pts.append(T["trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"](
            transforms=[tf] * transforms, velocities=[twist() for _ in range(velocities)], accelerations=[twist()],
            time_from_start=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0)))
    h = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=7), frame_id="world")
    return bytes(TS.serialize_cdr(T[TRAJ](header=h, joint_names=["base_link"], points=pts), TRAJ))


def _padding(raw, msgtype):
    """The byte positions of ``raw`` whose value the decode ignores (CDR alignment padding)."""
    ref = TS.deserialize_cdr(raw, msgtype)
    pads = []
    for j in range(4, len(raw)):
        b = bytearray(raw)
        b[j] ^= 0xA5
        try:
            same = repr(TS.deserialize_cdr(bytes(b), msgtype)) == repr(ref)
        except Exception:
            same = False
        if same:
            pads.append(j)
    return pads


def _full(raws, msgtype, paths):
    msgs = [TS.deserialize_cdr(r, msgtype) for r in raws]
    return {p: np.array([get_path(m, p) for m in msgs]) for p in paths}


def _assert_same(got, want):
    assert list(got) == list(want)
    for p in want:
        assert got[p].dtype.kind == want[p].dtype.kind, p
        assert np.array_equal(got[p], want[p], equal_nan=True), p


@pytest.mark.parametrize("block", [columns.BLOCK, 7])
def test_columns_of_mixed_layouts_equal_a_full_decode(monkeypatch, block):
    monkeypatch.setattr(columns, "BLOCK", block)   # 7: a stream compared a few messages at a time
    rng = np.random.default_rng(11)
    stream = []
    for k in range(60):
        # the layout of most messages, frame ids of other lengths, a big-endian message,
        # a negative stamp and stray padding bytes (a serializer that leaves its buffer as is)
        frame = ("world", "map", "world_frame_long")[k % 7 % 3] if k % 5 == 0 else "world"
        raw = _odometry(rng, sec=-3 if k == 17 else k, frame=frame, little=k != 23)
        if k in (31, 32):
            pads = _padding(raw, ODOM)
            assert pads, "an Odometry in 'world' has padding bytes"
            b = bytearray(raw)
            b[pads[0]] = 0x7F
            raw = bytes(b)
        stream.append(raw)
    learned = []
    real = columns._learn

    def spy(raw, *a):
        learned.append(len(raw))
        return real(raw, *a)

    monkeypatch.setattr(columns, "_learn", spy)
    got = read_columns(stream, ODOM, ODOM_PATHS, TS)
    _assert_same(got, _full(stream, ODOM, ODOM_PATHS))
    assert got["header.stamp.sec"][17] == -3
    # at most MAX_LAYOUTS layouts are learned; whatever is left is decoded, still exact
    assert 2 <= len(learned) <= columns.MAX_LAYOUTS


def test_columns_read_a_trajectory_and_its_second_point_alike():
    rng = np.random.default_rng(5)
    stream = [_trajectory(rng, k, points=2 if k in (4, 9) else 1) for k in range(20)]
    _assert_same(read_columns(stream, TRAJ, TRAJ_PATHS, TS), _full(stream, TRAJ, TRAJ_PATHS))


def test_columns_of_one_layout_are_read_without_decoding_each_message(monkeypatch):
    rng = np.random.default_rng(3)
    stream = [_odometry(rng, k) for k in range(200)]
    want = _full(stream, ODOM, ODOM_PATHS)
    calls = []
    real = TS.deserialize_cdr

    class Counting:
        def __getattr__(self, name):
            return getattr(TS, name)

        def deserialize_cdr(self, raw, typ):
            calls.append(typ)
            return real(raw, typ)

    _assert_same(read_columns(stream, ODOM, ODOM_PATHS, Counting()), want)
    assert len(calls) == 1   # the message the layout was learned from


def test_a_message_of_the_same_size_but_another_layout_is_not_read_from_the_first_ones_offsets():
    # 7 transforms and no velocity, or 6 transforms and 1 velocity: 508 bytes either way.
    rng = np.random.default_rng(9)
    a = [_trajectory(rng, k, transforms=7, velocities=0) for k in range(3)]
    b = _trajectory(rng, 3, transforms=6, velocities=1)
    assert len(a[0]) == len(b)
    path = ("points.0.transforms.6.translation.x",)
    _assert_same(read_columns(a, TRAJ, path, TS), _full(a, TRAJ, path))
    with pytest.raises(IndexError):   # b has no seventh transform: a full decode says so too
        read_columns(a + [b], TRAJ, path, TS)


def test_columns_refuse_a_path_that_is_no_number():
    rng = np.random.default_rng(1)
    with pytest.raises(ValueError, match="header.frame_id"):
        read_columns([_odometry(rng, 0)], ODOM, ("header.frame_id",), TS)
    with pytest.raises(IndexError):   # as a full decode: the stream has no second point
        read_columns([_trajectory(rng, 0)], TRAJ, ("points.1.transforms.0.translation.x",), TS)
    assert read_columns([], ODOM, ODOM_PATHS, TS)["pose.pose.position.x"].shape == (0,)


def test_diagnostics_columns_of_two_layouts_equal_the_rows():
    rng = np.random.default_rng(2)
    a, b = ["law", "t", "u1", "x.z1"], ["extra", "t", "u1", "y.z1"]
    rows = [dict(zip(a if k % 3 else b, rng.normal(size=4))) for k in range(30)]
    rows.append(dict(zip(reversed(a), rng.normal(size=4))))   # the same labels in another order
    got = _diagnostics_columns(rows)
    labels = sorted({k for r in rows for k in r})
    assert list(got) == labels
    for lab in labels:
        assert np.array_equal(got[lab], np.array([r.get(lab, np.nan) for r in rows]), equal_nan=True), lab
