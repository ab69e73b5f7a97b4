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
    from fo_quad_msgs.ros.node import descriptor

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
