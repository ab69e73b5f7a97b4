"""Every scenario field reaches the node graph: for each field, a scenario that differs from the
base in that field alone runs over the graph (the composed graph: the same nodes and parameters
over DDS in one process, 1 s a run instead of 5; test_graph.py runs the separate processes with
their parameter files) and equals the in-process run, and the in-process run shows the field
matters (it differs from the base run), so a graph that dropped the field would fail.  The field
list is taken from the dataclass: a new field without a case here fails the coverage test.
"""

from dataclasses import fields

import numpy as np
import pytest

from fo_quad_sim.launch.bringup import run_graph
from fo_quad_sim.model.scenario import Scenario
from fo_quad_msgs.codec import encode_state
from fo_quad_sim.offline.analysis import analyze, read_run
from fo_quad_sim.run.runner import simulate

BASE = dict(controller="lqr", duration=0.4, payload=2.0, tau=0.05)

# field -> the overrides of a case (the field, and what it needs to show)
CASES = {
    "controller": {"controller": "fopid"},
    "beta": {"controller": "rbf_adfobc", "beta": -0.5, "gains": {"frac_gain": 0.3}},
    "payload": {"payload": 4.0},
    "tau": {"tau": 0.02},
    "delay_channels": {"delay_channels": (1, 2, 3, 4)},
    "tau_schedule": {"tau_schedule": ((0.1, 0.01), (0.25, 0.08))},
    "jitter": {"jitter": 0.01, "seed": 2},
    "noise": {"noise": {"x": 0.05, "vz": 0.1, "theta": 0.01}, "seed": 3},
    "duration": {"duration": 0.25},
    "dt": {"dt": 0.0005},
    "control_dt": {"control_dt": 0.002},
    "trajectory": {"trajectory": "figure8"},
    "trajectory_params": {"trajectory_params": {"radius": 3.0}},
    "initial_position": {"initial_position": (0.5, -0.5, 0.2)},
    "initial_yaw": {"initial_yaw": 0.7},
    "yaw_source": {"yaw_source": "measured", "initial_yaw": 0.7},
    "max_tilt": {"max_tilt": 0.1},
    "u1_min": {"u1_min": 25.0},
    "u1_max": {"u1_max": 12.0},
    "disturbances": {"disturbances": ({"kind": "step", "channel": 1, "value": 3.0, "t0": 0.1},)},
    "plant": {"plant": {"m": 2.5, "Ix": 0.02}},
    "gains": {"gains": {"r": 5.0}},
    "window": {"window": (0.1, 0.3)},
    "divergence_bound": {"divergence_bound": 0.05},
    "seed": {"seed": 5, "disturbances": ({"kind": "gust", "channel": 1, "rms": 3.0, "f_lo": 1.0, "f_hi": 5.0},)},
}


def test_every_scenario_field_has_a_case():
    assert set(CASES) == {f.name for f in fields(Scenario)}


def _differs(a, b) -> bool:
    """Whether two in-process runs differ (length, states, commands or metrics)."""
    if len(a.t) != len(b.t):
        return True
    for xa, xb in ((a.x, b.x), (a.u, b.u)):
        if np.max(np.abs(np.asarray(xa) - np.asarray(xb))) > 1e-9:
            return True
    sa, sb = a.summary(), b.summary()
    return sa["rmse"] != sb["rmse"] or sa.get("stable") != sb.get("stable")


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_field_matters_in_process(name):
    over = dict(CASES[name])
    sc = Scenario(**{**BASE, **over})
    # the case without the field itself (its helpers kept): the field alone makes the difference
    without = {k: v for k, v in over.items() if k != name}
    ref = Scenario(**{**BASE, **without})
    assert getattr(sc, name) != getattr(ref, name)
    assert _differs(simulate(sc), simulate(ref)), f"{name} changes nothing in {sc}"


@pytest.mark.ros
@pytest.mark.parametrize("name", sorted(CASES))
def test_the_field_reaches_the_graph(name, tmp_path, ros_domain):
    from test_graph import _assert_matches_in_process

    sc = Scenario(**{**BASE, **CASES[name]})
    bag = tmp_path / "bag"
    res = run_graph(sc, bag=str(bag), compose=True, domain=ros_domain)
    log = simulate(sc)
    if log.stable and sc.control_dt != sc.dt:
        # the bag has a row per control step, the in-process log one per plant step
        assert res.ok, res.error
        run, k = read_run(bag), int(round(sc.control_dt / sc.dt))
        assert len(run.t) == len(log.t) // k
        np.testing.assert_allclose(run.t, np.asarray(log.t)[::k], atol=1e-12, rtol=0)
        enc = np.array([encode_state(x) for x in np.asarray(log.x)[::k]])
        np.testing.assert_allclose(run.odom, enc, atol=1e-9, rtol=0)
        np.testing.assert_allclose(run.u, np.asarray(log.u)[::k], atol=1e-9, rtol=0)
    elif log.stable:
        assert res.ok, res.error
        _assert_matches_in_process(bag, sc)
    else:   # the run diverges: the graph stops at the same step, for the same reason
        ours, theirs = analyze(bag), log.summary()
        assert ours["stable"] is False and ours["steps"] == theirs["steps"], (ours, theirs)
        assert theirs["cause"] in ours["cause"], ours["cause"]     # the plant's own words, in the bag
