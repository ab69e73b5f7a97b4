"""What `sim` flies reaches the node graph unchanged, for generated scenarios.

`fo-quad run` writes a ROS parameter file (YAML) that rcl reads, and hands structured values
(noise, disturbances, the delay schedule) as JSON strings the plant parses.  Each example here
builds a scenario the way `sim` takes it, writes the bringup's parameter file, builds each node
from that file with rcl's own parser (in this process), and compares what the node holds with the
scenario: the plant's scenario, the reference's trajectory, each controller's law configuration.
"""

import json
import math

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from fo_quad_control.contract import get_spec  # noqa: E402
from fo_quad_msgs.errors import ConfigError  # noqa: E402
from fo_quad_msgs.params import MAX_SEED  # noqa: E402
from fo_quad_sim.launch.bringup import node_parameters, write_params  # noqa: E402
from fo_quad_sim.model.scenario import scenario_from_mapping  # noqa: E402

pytestmark = pytest.mark.ros

DT = 0.001
CHANNELS = ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "dphi", "dtheta", "dpsi")

# numbers as people write them: tiny and huge magnitudes (exponent form), whole numbers, signs
small = st.one_of(st.floats(1e-9, 1e-3), st.sampled_from([1e-5, 2.5e-7, 1e-3, 3e-4]))
positive = st.one_of(small, st.floats(1e-3, 1e3), st.integers(1, 1000), st.sampled_from([1e5, 2e6]))
signed = st.one_of(positive, positive.map(lambda v: -v), st.just(0.0), st.just(0))


def _steps(lo, hi):
    return st.integers(lo, hi).map(lambda k: round(k * DT, 9))


disturbance = st.one_of(
    st.fixed_dictionaries({"kind": st.just("step"), "channel": st.integers(1, 6), "value": signed,
                           "t0": st.floats(0.0, 30.0)}),
    st.fixed_dictionaries({"kind": st.just("sine"), "channel": st.integers(1, 6), "amplitude": signed,
                           "freq": positive}),
    st.fixed_dictionaries({"kind": st.just("gust"), "channel": st.integers(1, 6), "rms": positive,
                           "seed": st.integers(0, MAX_SEED)}),
)

gains = st.one_of(
    st.fixed_dictionaries({}, optional={"r": positive, "q": st.lists(positive, min_size=3, max_size=3),
                                        "setpoint_bandwidth": positive}).map(lambda g: ("lqr", g)),
    st.fixed_dictionaries({}, optional={"kp": positive, "ki": small, "kd": positive,
                                        "lam": st.floats(1e-3, 1.99), "wb": small}).map(lambda g: ("fopid", g)),
    st.fixed_dictionaries({}, optional={"c1": positive, "eps": small, "nu1": small, "tau_hat": _steps(1, 500),
                                        "beta": st.floats(-0.99, 0.99)}).map(lambda g: ("rbf_adfobc", g)),
)

scenarios = st.fixed_dictionaries(
    {"law": gains},
    optional={
        "noise": st.dictionaries(st.sampled_from(CHANNELS), st.one_of(small, st.floats(0.0, 1.0)), max_size=4),
        "disturbances": st.lists(disturbance, max_size=3),
        "tau_schedule": st.lists(st.tuples(st.floats(0.0, 30.0), _steps(0, 300)), max_size=3),
        "tau": _steps(0, 300), "jitter": _steps(0, 20),
        "payload": signed, "initial_yaw": st.floats(-7.0, 7.0), "beta": st.floats(-0.99, 0.99),
        "initial_position": st.tuples(signed, signed, signed).filter(lambda p: max(map(abs, p)) < 50),
        "plant": st.fixed_dictionaries({}, optional={"m": positive, "Ix": small, "Iz": positive}),
        "seed": st.one_of(st.integers(0, 10), st.integers(0, MAX_SEED), st.just(MAX_SEED)),
        "trajectory_params": st.fixed_dictionaries({}, optional={"radius": positive, "omega": small}),
        "max_tilt": st.floats(0.01, 1.5), "u1_max": positive, "divergence_bound": positive,
    })


def _scenario(draw):
    d = dict(draw)
    law, g = d.pop("law")
    try:
        sc = scenario_from_mapping(dict(d, controller=law, gains=g, duration=1.0, window=(0.0, 1.0)))
        get_spec(law).config_type.from_dict(get_spec(law).overrides(sc.gains, sc.beta))
    except (ConfigError, ValueError):
        return None
    return sc


@pytest.fixture(scope="module")
def ros_context():
    import os

    from fo_quad_sim.launch.bringup import DomainLease, graph_env

    with DomainLease() as lease:
        env = graph_env(lease.domain)
        for k in ("ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"):
            os.environ[k] = env[k]
        import rclpy

        ctx = rclpy.context.Context()
        rclpy.init(context=ctx)
        try:
            yield ctx
        finally:
            rclpy.shutdown(context=ctx)


def _node(cls, ctx, path):
    return cls(context=ctx, cli_args=["--ros-args", "--params-file", str(path)])


def _same(a, b):
    """Equal, with floats compared exactly (a value must arrive as written, not close to it)."""
    if isinstance(a, float) or isinstance(b, float):
        numbers = isinstance(a, (int, float)) and isinstance(b, (int, float))
        return numbers and (a == b or (math.isnan(a) and math.isnan(b)))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return a == b


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.filter_too_much])
@given(draw=scenarios)
@example(draw={"law": ("lqr", {"r": 1}), "noise": {"x": 1e-5}, "seed": MAX_SEED})
@example(draw={"law": ("rbf_adfobc", {"variant": "stable", "per_channel": {"x": {"c1": 3}, "yaw": {"h": 1e-5}}})})
@example(draw={"law": ("fopid", {"kp": 2}), "tau_schedule": [(1.0, 0.1)], "payload": 3,
               "disturbances": [{"kind": "sine", "channel": 3, "amplitude": 1e-5, "freq": 2}]})
def test_what_sim_takes_reaches_every_node_unchanged(draw, ros_context, tmp_path_factory):
    from fo_quad_control.ros.attitude import AttitudeControllerNode
    from fo_quad_control.ros.position import PositionControllerNode
    from fo_quad_sim.ros.plant import PLANT_FIELDS, PlantNode
    from fo_quad_sim.ros.reference import ReferenceNode

    sc = _scenario(draw)
    hypothesis.assume(sc is not None)
    path = write_params(node_parameters(sc, bag=None), tmp_path_factory.mktemp("p") / "params.yaml")
    want = sc.to_dict()

    plant = _node(PlantNode, ros_context, path)
    try:
        got = plant.sc.to_dict()
        for name in PLANT_FIELDS + ("disturbances", "tau_schedule", "noise", "plant"):
            assert _same(got[name], want[name]), (name, got[name], want[name])
        assert _same(scenario_from_mapping(json.loads(plant.scenario_json)).to_dict(), want)
    finally:
        plant.destroy_node()

    ref = _node(ReferenceNode, ros_context, path)
    try:
        assert ref.get_parameter("trajectory").value == sc.trajectory
        assert _same(json.loads(ref.get_parameter("trajectory_params").value), dict(sc.trajectory_params))
        for k in ("dt", "control_dt", "duration"):
            assert _same(getattr(ref, k), want[k]), k
    finally:
        ref.destroy_node()

    spec = get_spec(sc.controller)
    law = spec.config_type.from_dict(spec.overrides(sc.gains, sc.beta))
    for cls in (PositionControllerNode, AttitudeControllerNode):
        node = _node(cls, ros_context, path)
        try:
            assert node.law_name == sc.controller
            assert spec.config_type.from_dict(node.law_overrides(sc.controller, node.gains[sc.controller],
                                                                 node.extra["beta"])) == law, cls.__name__
            if cls is PositionControllerNode:
                for k in ("max_tilt", "yaw_source"):
                    assert _same(node.extra[k], want[k]), k
                assert _same(node.extra["u1_max"], math.inf if sc.u1_max is None else sc.u1_max)
        finally:
            node.destroy_node()
