"""Scenario config: YAML loading and clear errors for bad values."""

import json
import math

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from fo_quad_sim import cli
from fo_quad_sim.model.scenario import ConfigError, Scenario, load_scenario, scenario_from_mapping


@pytest.mark.parametrize("field,value,match", [
    ("controller", "pid9000", r"scenario\.controller must be one of"),
    ("beta", 1.0, r"scenario\.beta must lie in \(-1, 1\)"),
    ("beta", -1.5, r"scenario\.beta"),
    ("beta", float("nan"), r"scenario\.beta must be finite"),
    ("tau", -0.01, r"scenario\.tau must be >= 0"),
    ("tau", 0.0015, r"scenario\.tau = 0\.0015 s is not an integer multiple"),
    ("dt", 0.0, r"scenario\.dt must lie in \(0, 1\]"),
    ("dt", -1e-3, r"scenario\.dt must lie in \(0, 1\]"),
    ("control_dt", 0.0015, r"control_dt"),
    ("duration", 0, r"scenario\.duration must be > 0"),
    ("trajectory", "spiral", r"scenario\.trajectory must be one of"),
    ("yaw_source", "compass", r"scenario\.yaw_source"),
    ("max_tilt", 2.0, r"scenario\.max_tilt"),
    ("delay_channels", (5,), r"scenario\.delay_channels"),
    ("payload", "heavy", r"scenario\.payload must be a number"),
    ("plant", {"mass": 1.0}, r"scenario\.plant has unknown key 'mass'"),
    ("gains", {"kp": 1.0}, r"unknown RBFADFOBCConfig key"),
    ("window", (5.0, 1.0), r"scenario\.window"),
])
def test_bad_value_names_the_field(field, value, match):
    with pytest.raises(ConfigError, match=match):
        Scenario(**{field: value})


def test_unknown_key_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown scenario key\(s\) \['speed'\]"):
        scenario_from_mapping({"speed": 3})
    with pytest.raises(ConfigError, match="does not exist"):
        load_scenario(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scenario(bad)


def test_yaml_round_trip(tmp_path):
    sc = Scenario(controller="fopid", payload=4.0, tau=0.1, initial_yaw=math.pi, u1_max=30.0)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"scenario": sc.to_dict()}))
    assert load_scenario(path) == sc
    assert load_scenario(path, tau=0.05).tau == 0.05


def test_shipped_configs_load():
    import glob
    import os
    here = os.path.join(os.path.dirname(__file__), "..", "config")
    files = [f for f in glob.glob(os.path.join(here, "*.yaml")) if "scenario:" in open(f).read()]
    assert files
    for f in files:
        load_scenario(f)
    assert load_scenario(os.path.join(here, "default.yaml")) == Scenario()


def test_cli_json(capsys):
    assert cli.main(["sim", "--controller", "lqr", "--duration", "2", "--tau", "0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("rmse", "u_rms", "stable", "duration", "controller", "beta", "payload", "tau"):
        assert key in out
    assert out["stable"] is True and len(out["u_rms"]) == 4 and out["duration"] == 2.0


def test_cli_bad_input_exit_2(capsys):
    assert cli.main(["sim", "--beta", "3"]) == 2
    err = capsys.readouterr().err
    assert "scenario.beta must lie in (-1, 1), got 3.0" in err
    assert cli.main(["sim", "--config", "/nonexistent/x.yaml"]) == 2


_values = st.one_of(st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True),
                    st.text(max_size=5), st.lists(st.floats(-2, 2), max_size=4),
                    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(data=st.dictionaries(st.sampled_from(
    ["controller", "beta", "payload", "tau", "dt", "control_dt", "duration", "trajectory",
     "initial_yaw", "max_tilt", "u1_min", "u1_max", "window", "seed", "plant", "gains",
     "delay_channels", "disturbances", "bogus"]), _values, max_size=4))
def test_fuzz_only_config_error(data):
    try:
        scenario_from_mapping(data)
    except ConfigError:
        pass


@pytest.mark.parametrize("data", [{"dt": 1.797693134862316e+299}, {"control_dt": 1.7e308, "dt": 1e-6},
                                  {"tau": 1.7e308}, {"dt": 2.0}])
def test_huge_steps_and_delays_are_config_errors(data):
    # Found by the fuzz above with a random seed: dt * 1e9 overflowed round().
    with pytest.raises(ConfigError):
        scenario_from_mapping(data)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(name=st.sampled_from(["lqr", "fopid", "rbf_adfobc"]),
       data=st.dictionaries(st.sampled_from(
           ["q", "r", "kp", "ki", "kd", "lam", "mu", "n", "wb", "wh", "gravity_ff", "setpoint_rate",
            "setpoint_bandwidth", "beta", "variant", "tau_hat", "substeps", "estimate_bounds", "y1_leak",
            "tilt_limit", "fo_start", "per_channel", "c1", "gamma2", "eps", "rho_term", "bogus"]),
           _values, max_size=4))
def test_fuzz_controller_configs_only_config_error(name, data):
    """What a parameter set reaches: only ConfigError ever comes out of a law's config."""
    from fo_quad_control.config import ConfigError as CE
    from fo_quad_control.contract import get_spec

    try:
        get_spec(name).config_type.from_dict(data)
    except CE:
        pass


def test_node_parameters_carry_beta_once():
    from fo_quad_sim.launch.bringup import node_parameters

    for sc, beta in ((Scenario(beta=-0.5), -0.5), (Scenario(beta=-0.5, gains={"beta": 0.3}), 0.3),
                     (Scenario(controller="lqr", beta=0.1), 0.1)):
        params = node_parameters(sc, bag=None)
        for node in ("position_controller", "attitude_controller"):
            assert params[node]["beta"] == beta
            assert not any(k.endswith(".beta") for k in params[node])
