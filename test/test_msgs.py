"""The message contract without DDS: the odometry codec, the loopback profile, parameter specs
and the ROS descriptors built from them."""

import math

import numpy as np
import pytest

from fo_quad_control.laws.fopid import FOPIDConfig
from fo_quad_control.laws.lqr import LQRConfig
from fo_quad_control.laws.rbf_adfobc import RBFADFOBCConfig
from fo_quad_msgs.errors import BagError, BatchError, ConfigError, FoQuadError, GraphError
from fo_quad_msgs.params import ParamSpec, spec_of
from fo_quad_sim.model.scenario import Scenario


def test_odometry_round_trip():
    from nav_msgs.msg import Odometry

    from fo_quad_msgs.convert import odometry_to_state, state_to_odometry

    rng = np.random.default_rng(7)
    for _ in range(500):
        x = list(rng.uniform(-3, 3, 12))
        x[8] = rng.uniform(-1.4, 1.4)   # pitch away from the ZYX singularity
        x[6] = rng.uniform(-3.1, 3.1)
        x[10] = rng.uniform(-3.1, 3.1)
        back = odometry_to_state(state_to_odometry(x, 123, Odometry()))
        np.testing.assert_allclose(back, x, atol=1e-12, rtol=0)
    # Unwrapping keeps yaw continuous across +-pi.
    x = [0.0] * 12
    x[10] = np.pi + 0.2
    back = odometry_to_state(state_to_odometry(x, 0, Odometry()), prev=[0.0] * 10 + [np.pi, 0.0])
    assert back[10] == pytest.approx(np.pi + 0.2, abs=1e-12)


def test_fastdds_profile_is_loopback_only():
    import xml.etree.ElementTree as ET

    from fo_quad_sim.launch.bringup import profile_path

    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    root = ET.parse(profile_path()).getroot()
    descs = root.findall(".//f:transport_descriptor", ns)
    assert descs
    for d in descs:
        kind = d.find("f:type", ns).text
        assert kind in ("UDPv4", "SHM"), kind
        if kind == "UDPv4":
            assert [a.text for a in d.findall("f:interfaceWhiteList/f:address", ns)] == ["127.0.0.1"]
    assert root.find(".//f:useBuiltinTransports", ns).text == "false"
    assert not root.findall(".//f:metatrafficMulticastLocatorList", ns)
    assert not root.findall(".//f:multicastLocatorList", ns)
    addrs = [a.text for a in root.findall(".//f:locator/f:udpv4/f:address", ns)]
    assert addrs and set(addrs) == {"127.0.0.1"}


@pytest.mark.parametrize("spec, good, bad, words", [
    (ParamSpec(lo=-1.0, hi=1.0, lo_open=True, hi_open=True), (-0.999, 0.0, 0.999), (-1.0, 1.0, 3.0),
     "must lie in (-1, 1)"),
    (ParamSpec(lo=0.0, lo_open=True), (1e-300, 5.0), (0.0, -1.0), "must be > 0"),
    (ParamSpec(lo=0.0), (0.0, 7.0), (-1e-9,), "must be >= 0"),
    (ParamSpec(lo=0.0, hi=2.0), (0.0, 2.0), (2.0000001, -0.1), "must lie in [0, 2]"),
])
def test_spec_ranges_open_and_closed(spec, good, bad, words):
    for v in good:
        assert spec.check("law", "k", v) == v
    for v in bad:
        with pytest.raises(ConfigError, match=r"^law\.k " + words.replace("(", r"\(").replace(")", r"\)")
                           .replace("[", r"\[").replace("]", r"\]")):
            spec.check("law", "k", v)
    for v in (float("nan"), float("inf"), "3", True, None):
        with pytest.raises(ConfigError, match="law.k must be"):
            spec.check("law", "k", v)


def test_integer_and_choice_specs():
    n = spec_of(FOPIDConfig, "n")
    assert n.check("fopid", "n", 3) == 3
    for v in (0, 2.0, True):
        with pytest.raises(ConfigError, match="fopid.n must be an integer >= 1"):
            n.check("fopid", "n", v)
    with pytest.raises(ConfigError, match=r"fopid.setpoint_rate must be one of"):
        FOPIDConfig(setpoint_rate="guess")


def test_every_law_field_rejects_what_its_spec_rejects():
    """The dataclass refuses exactly the values outside its spec (one source of truth)."""
    for cls, owner in ((LQRConfig, "lqr"), (FOPIDConfig, "fopid"), (RBFADFOBCConfig, "rbf_adfobc")):
        for f in cls.__dataclass_fields__.values():
            spec = spec_of(f)
            if spec is None or spec.choices or f.name.startswith("_"):
                continue
            if spec.lo is not None:
                below = spec.lo if spec.lo_open else spec.lo - 1
                value = tuple([below] * len(f.default)) if isinstance(f.default, tuple) else below
                with pytest.raises(ConfigError, match=rf"{owner}\.{f.name}"):
                    cls(**{f.name: value})


def test_law_ranges_are_their_own_not_another_laws():
    # The old suffix table gave rbf_adfobc.lam FOPID's cap of 2 and rbf_adfobc.r a floor of 1e-12.
    assert RBFADFOBCConfig(lam=5.0).lam == 5.0 and spec_of(RBFADFOBCConfig, "lam").hi is None
    assert RBFADFOBCConfig(r=0.0).r == 0.0
    with pytest.raises(ConfigError, match="fopid.lam must lie in"):
        FOPIDConfig(lam=2.0)
    assert spec_of(Scenario, "beta") == spec_of(RBFADFOBCConfig, "beta")


def test_one_error_family():
    for cls in (ConfigError, BagError, BatchError, GraphError):
        assert issubclass(cls, FoQuadError)
    for cls in (ConfigError, BagError, BatchError):
        assert issubclass(cls, ValueError)   # callers catching bad values keep working


def test_ros_descriptors_come_from_the_specs():
    pytest.importorskip("rcl_interfaces")
    from fo_quad_msgs.ros.parameters import descriptor

    d = descriptor("fopid.lam", 0.6861, spec=spec_of(FOPIDConfig, "lam"))
    assert [(r.from_value, r.to_value) for r in d.floating_point_range] == [(0.0, 2.0)]
    assert "integral order lambda; in (0, 2)" in d.description
    d = descriptor("rbf_adfobc.lam", 2.0, spec=spec_of(RBFADFOBCConfig, "lam"))
    assert list(d.floating_point_range) == [] and "> 0" in d.description
    d = descriptor("rbf_adfobc.r", 0.1, spec=spec_of(RBFADFOBCConfig, "r"))
    assert list(d.floating_point_range) == [] and ">= 0" in d.description and "[1/s]" in d.description
    d = descriptor("max_tilt", math.pi / 2, spec=spec_of(Scenario, "max_tilt"))
    assert [(r.from_value, r.to_value) for r in d.floating_point_range] == [(0.0, math.pi / 2)]
    assert "(see docs)" not in d.description


@pytest.mark.parametrize("loop", ["position", "attitude", "plant"])
def test_the_fixed_layout_bytes_are_the_message_the_slow_path_builds(loop):
    # The diagnostics publishers append the values to a layout serialized once: the bytes must
    # be those of the labelled message built field by field, for any values (same length, same
    # content; the serializer leaves its alignment padding unset, so those bytes may differ).
    pytest.importorskip("rclpy")
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64MultiArray

    from fo_quad_control.contract import diagnostics_layout
    from fo_quad_msgs.ros.layout import FixedLayoutPublisher, layout_message
    from fo_quad_sim.ros.plant import RT_LAYOUT

    labels = RT_LAYOUT if loop == "plant" else diagnostics_layout(loop)
    assert list(labels) == sorted(labels)
    sent = []

    class Pub:
        def publish(self, raw):
            sent.append(raw)

    fixed = FixedLayoutPublisher(Pub(), labels)
    rng = np.random.default_rng(3)
    for _ in range(20):
        vals = list(rng.normal(0, 1e3, len(labels)))
        vals[rng.integers(len(labels))] = math.nan
        vals[rng.integers(len(labels))] = -math.inf
        fixed.publish(vals)
        slow = bytes(serialize_message(layout_message(labels, vals)))
        assert len(sent[-1]) == len(slow) and sent[-1][-8 * len(labels):] == slow[-8 * len(labels):]
        back, ref = (deserialize_message(raw, Float64MultiArray) for raw in (sent[-1], slow))
        assert back.layout == ref.layout and [d.label for d in back.layout.dim] == list(labels)
        assert [(d.size, d.stride) for d in back.layout.dim] == [(1, 1)] * len(labels)
        np.testing.assert_array_equal(np.asarray(back.data), np.asarray(vals))


def test_every_per_step_message_from_its_template_equals_the_filled_message():
    # The nodes publish their per-step messages as bytes written into a template; each must
    # read back as the message the field-by-field path fills, for any values and stamps.
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import Transform, Twist, Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    from fo_quad_msgs.convert import fill_reference, ns_to_stamp, state_to_odometry
    from fo_quad_msgs.reference import RefSample
    from fo_quad_msgs.ros.codecs import clock_packer, odometry_packer, reference_packer, stamped_packer

    def same(raw, msg):
        # compare through a second serialization of both (padding bytes aside, the same message)
        back = deserialize_message(raw, type(msg))
        assert back == msg
        assert len(raw) == len(bytes(serialize_message(msg)))

    rng = np.random.default_rng(11)
    odom, clock, ref = odometry_packer(), clock_packer(), reference_packer()
    w = WrenchStamped()
    w.header.frame_id = "base_link"
    a = Vector3Stamped()
    a.header.frame_id = "world"
    thrust = stamped_packer(w, ("wrench.force.z",))
    torque = stamped_packer(w, ("wrench.torque.x", "wrench.torque.y", "wrench.torque.z"))
    att = stamped_packer(a, ("vector.x", "vector.y", "vector.z"))
    for ns in [0, 1, 999_999_999, 1_000_000_000, 29_999_000_000] + list(rng.integers(0, 10**12, 20)):
        ns = int(ns)
        x = list(rng.uniform(-5, 5, 12))
        x[8] = rng.uniform(-1.4, 1.4)
        same(odom(ns, x), state_to_odometry(x, ns, Odometry()))
        c = Clock()
        ns_to_stamp(ns, c.clock)
        same(clock(ns), c)
        r = RefSample(pos=tuple(rng.normal(size=3)), vel=tuple(rng.normal(size=3)), acc=tuple(rng.normal(size=3)),
                      jerk=(0.0, 0.0, 0.0), yaw=float(rng.uniform(-3, 3)), yaw_rate=float(rng.normal()))
        same(ref(ns, r), fill_reference(r, ns, MultiDOFJointTrajectory(), MultiDOFJointTrajectoryPoint,
                                        Transform, Twist))
        u = [float(v) for v in rng.normal(0, 10, 4)]
        m = WrenchStamped()
        m.header.frame_id = "base_link"
        ns_to_stamp(ns, m.header.stamp)
        m.wrench.force.z = u[0]
        same(thrust(ns, u[:1]), m)
        m = WrenchStamped()
        m.header.frame_id = "base_link"
        ns_to_stamp(ns, m.header.stamp)
        m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z = u[1:]
        same(torque(ns, u[1:]), m)
        m = Vector3Stamped()
        m.header.frame_id = "world"
        ns_to_stamp(ns, m.header.stamp)
        m.vector.x, m.vector.y, m.vector.z = u[1:]
        same(att(ns, u[1:]), m)


def _readers():
    """(name, reader, packer, values of a random message) for each per-step message a node reads."""
    from fo_quad_msgs.codec import encode_state
    from fo_quad_msgs.ros.codecs import (attitude_codec, odometry_packer, odometry_reader, reference_packer,
                                        reference_reader, thrust_codec, torque_codec)
    from fo_quad_msgs.reference import RefSample

    def odom_vals(rng):
        x = list(rng.uniform(-5, 5, 12))
        x[8] = rng.uniform(-1.4, 1.4)
        return x, tuple(encode_state(x))

    def ref_vals(rng):
        r = RefSample(pos=tuple(rng.normal(size=3)), vel=tuple(rng.normal(size=3)), acc=tuple(rng.normal(size=3)),
                      jerk=(0.0, 0.0, 0.0), yaw=float(rng.uniform(-3, 3)), yaw_rate=float(rng.normal()))
        return r, None

    out = [("odom", odometry_reader(), odometry_packer(), odom_vals),
           ("reference", reference_reader(), reference_packer(), ref_vals)]
    for name, c in (("thrust", thrust_codec), ("torque", torque_codec), ("attitude", attitude_codec)):
        n = len(c.fields)
        out.append((name, c.reader(), c.packer(), lambda rng, n=n: (tuple(float(v) for v in rng.normal(0, 10, n)),
                                                                    None)))
    return out


def _slow(reader, raw):
    """The truth: the message deserialized by rclpy, its fields picked one by one."""
    from rclpy.serialization import deserialize_message

    from fo_quad_msgs.ros.raw import _get

    msg = deserialize_message(raw, reader.msg_type)
    return tuple(_get(msg, p) for p in reader.paths)


def test_every_per_step_message_reads_back_from_its_bytes_what_was_written():
    # What a node reads out of the bytes must be what rclpy's deserialization gives, and what
    # the sending node wrote: stamps and values, for the bytes of the templates (the graph's
    # own messages) and for the same message serialized field by field.
    pytest.importorskip("rclpy")
    from rclpy.serialization import deserialize_message, serialize_message

    rng = np.random.default_rng(5)
    for name, read, pack, draw in _readers():
        rd = read.reader
        for ns in [0, 1, 999_999_999, 1_000_000_000] + [int(v) for v in rng.integers(0, 10**12, 10)]:
            sample, vals = draw(rng)
            raw = pack(ns, sample)
            assert rd.has_shape(raw), name
            got_ns, got = read(raw)
            truth = _slow(rd, raw)
            assert got_ns == ns and got == truth[2:], name
            if vals is not None:
                assert got == vals, name
            # the same message through rclpy's serializer (its own padding bytes)
            again = bytes(serialize_message(deserialize_message(raw, rd.msg_type)))
            assert rd.has_shape(again), name
            assert read(again) == (ns, got), name


def test_a_reader_ignores_padding_and_values_but_not_the_shape():
    # Bytes that are neither a string nor a length (values, padding) are free: any content
    # there reads as rclpy reads it, through the direct path.  A message of another shape
    # (other frame ids, more points) goes the slow way and still reads right.
    pytest.importorskip("rclpy")
    from rclpy.serialization import serialize_message

    rng = np.random.default_rng(17)
    for name, read, pack, draw in _readers():
        rd = read.reader
        raw = bytearray(pack(123_456_789, draw(rng)[0]))
        shape = set()
        for a, b, _ in rd._spans:
            shape.update(range(a, b))
        free = [i for i in range(len(raw)) if i not in shape]
        for _ in range(20):
            buf = bytearray(raw)
            for i in free:
                buf[i] = int(rng.integers(0, 256))
            buf = bytes(buf)
            assert rd.has_shape(buf), name
            got = rd.read(buf)
            np.testing.assert_array_equal(np.array(got, float), np.array(_slow(rd, buf), float), err_msg=name)
        # another shape: a frame id one character longer
        from rclpy.serialization import deserialize_message

        msg = deserialize_message(bytes(raw), rd.msg_type)
        msg.header.frame_id += "x"
        other = bytes(serialize_message(msg))
        assert not rd.has_shape(other), name
        assert rd.read(other) == _slow(rd, other), name
        # a flipped string byte (same length) is another shape too
        a, b, _ = rd._spans[-1]
        flipped = bytearray(raw)
        flipped[b - 2] ^= 0x01
        assert not rd.has_shape(bytes(flipped)), name


def test_a_reference_with_more_points_reads_its_first_point():
    pytest.importorskip("rclpy")
    from rclpy.serialization import deserialize_message, serialize_message

    from fo_quad_msgs.ros.codecs import reference_packer, reference_reader

    read, pack = reference_reader(), reference_packer()
    from fo_quad_sim.model.trajectories import make_trajectory

    raw = pack(2_000_000, make_trajectory("helix")(0.002))
    msg = deserialize_message(raw, read.reader.msg_type)
    msg.points.append(deserialize_message(raw, read.reader.msg_type).points[0])
    msg.points[1].transforms[0].translation.x = 99.0
    more = bytes(serialize_message(msg))
    assert not read.reader.has_shape(more)
    assert read(more) == read(raw)


def _random_refs(rng, n):
    from fo_quad_msgs.reference import RefSample

    return [RefSample(pos=tuple(rng.normal(size=3)), vel=tuple(rng.normal(size=3)), acc=tuple(rng.normal(size=3)),
                      jerk=(0.0, 0.0, 0.0), yaw=float(rng.uniform(-3, 3)), yaw_rate=float(rng.normal()))
            for _ in range(n)]


@pytest.mark.parametrize("points,step_ns", [(10, 1_000_000), (3, 4_000_000), (1, 1_000_000)])
def test_a_reference_segment_is_the_message_fill_segment_builds_and_reads_back_point_by_point(points, step_ns):
    # The reference node sends segments as bytes from a template; each must be the message
    # the field-by-field path builds (point i at the stamp plus i * step), and the position
    # loop's reader must give every point at its own time, from the bytes or, for any other
    # shape (the run's shorter last segment), from rclpy's deserialization.
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import Transform, Twist
    from rclpy.serialization import deserialize_message, serialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

    from fo_quad_msgs.codec import euler_to_quat
    from fo_quad_msgs.convert import fill_segment, reference_from_values
    from fo_quad_msgs.ros.codecs import segment_packer, segment_reader

    rng = np.random.default_rng(5)
    pack, read = segment_packer(points, step_ns), segment_reader(points, step_ns)
    for ns in [0, 999_999_999, 29_990_000_000] + [int(v) for v in rng.integers(0, 10**12, 10)]:
        for n in sorted({points, max(1, points - 1), 1}):
            refs = _random_refs(rng, n)
            raw = pack(ns, refs)
            want = fill_segment(refs, ns, step_ns, MultiDOFJointTrajectory(), MultiDOFJointTrajectoryPoint,
                                Transform, Twist)
            back = deserialize_message(raw, MultiDOFJointTrajectory)
            assert back == want
            assert len(raw) == len(bytes(serialize_message(want)))
            assert [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in back.points] == \
                [i * step_ns for i in range(n)]
            assert read.reader.has_shape(raw) == (n == points)
            got = read(raw)
            assert [g[0] for g in got] == [ns + i * step_ns for i in range(n)]
            for (_, v), r in zip(got, refs):
                assert v == tuple(r.pos) + euler_to_quat(0.0, 0.0, r.yaw) + tuple(r.vel) + (r.yaw_rate,) + tuple(r.acc)
                s = reference_from_values(v, r.yaw)
                assert (s.pos, s.vel, s.acc, s.yaw_rate) == (r.pos, r.vel, r.acc, r.yaw_rate)
                assert s.yaw == pytest.approx(r.yaw, abs=1e-12)


def test_the_segment_reader_reads_a_one_point_reference_at_its_stamp():
    # A reference from another publisher (one point a message, as this node once sent it)
    # reads as one sample at its stamp.
    pytest.importorskip("rclpy")
    from fo_quad_msgs.ros.codecs import reference_packer, reference_reader, segment_reader

    rng = np.random.default_rng(8)
    r = _random_refs(rng, 1)[0]
    raw = reference_packer()(7_000_000, r)
    assert segment_reader(10, 1_000_000)(raw) == [reference_reader()(raw)]
    assert segment_reader(10, 1_000_000)(raw)[0][0] == 7_000_000


def test_a_segment_of_no_points_is_refused():
    pytest.importorskip("rclpy")
    from fo_quad_msgs.ros.codecs import segment_packer

    with pytest.raises(ValueError, match="at least one point"):
        segment_packer(0, 1_000_000)
