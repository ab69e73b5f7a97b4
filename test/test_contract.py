"""Every registered controller honours the loop contract."""

import math

import pytest

from fo_quad_control.contract import (
    AttitudeController,
    AttitudeSetpoint,
    PositionCommand,
    PositionController,
    available,
    make_controllers,
)
from fo_quad_control.ops.inversion import InversionConfig, invert
from fo_quad_control.params import NOMINAL
from fo_quad_sim.model.trajectories import Hover


@pytest.mark.parametrize("name", available())
def test_contract(name):
    pos, att = make_controllers(name, params=NOMINAL, dt=1e-3, inversion=InversionConfig())
    assert isinstance(pos, PositionController) and isinstance(att, AttitudeController)
    ref = Hover(z=0.0, yaw=0.0)(0.0)
    x = [0.0] * 12
    outs = []
    for _rep in range(2):
        pos.reset()
        att.reset()
        seq = []
        for k in range(50):
            cmd = pos.step(k * 1e-3, x, ref)
            assert isinstance(cmd, PositionCommand)
            tq = att.step(k * 1e-3, x, cmd.setpoint)
            assert len(tq) == 3 and all(math.isfinite(v) for v in tq)
            seq.append((cmd.u1, *cmd.setpoint, *tq))
        outs.append(seq)
        assert all(isinstance(v, float) for v in pos.internals().values())
    assert outs[0] == outs[1], "reset() must restore the initial condition"
    # At hover on the reference, the position loop asks for hover thrust and a level attitude.
    assert outs[0][0][0] == pytest.approx(NOMINAL.m * NOMINAL.g, rel=1e-9)
    assert outs[0][0][1:4] == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_unknown_controller():
    with pytest.raises(ValueError, match="controller must be one of"):
        make_controllers("mpc", params=NOMINAL, dt=1e-3, inversion=InversionConfig())


def test_inversion_round_trip_and_clipping():
    # Forces built from a known attitude invert back to that attitude (Eq. 13 -> Eq. 15).
    cfg = InversionConfig()
    phi, theta, psi, u1 = 0.2, -0.3, math.pi, 7.0
    ux = (math.sin(theta) * math.cos(phi) * math.cos(psi) + math.sin(phi) * math.sin(psi)) * u1
    uy = (math.sin(theta) * math.cos(phi) * math.sin(psi) - math.sin(phi) * math.cos(psi)) * u1
    uz = math.cos(theta) * math.cos(phi) * u1
    r = invert(ux, uy, uz, phi, theta, psi, cfg)
    assert (r.u1, r.phi_d, r.theta_d) == pytest.approx((u1, phi, theta), abs=1e-12)
    assert not r.clipped
    limited = InversionConfig(max_tilt=0.3, u1_min=0.0, u1_max=6.0)
    r = invert(100.0, -100.0, 5.0, 0.0, 0.0, math.pi, limited)
    assert r.clipped and abs(r.phi_d) <= 0.3 + 1e-12 and abs(r.theta_d) <= 0.3 + 1e-12
    r = invert(0.0, 0.0, -5.0, 0.0, 0.0, math.pi, limited)
    assert r.u1 == 0.0 and r.clipped
    r = invert(float("nan"), 1.0, float("inf"), 0.0, 0.0, 0.0, cfg)
    assert all(math.isfinite(v) for v in r[:3])


def test_lqr_prime_is_bumpless():
    from fo_quad_sim.model.trajectories import Helix
    pos, att = make_controllers("lqr", params=NOMINAL, dt=1e-3, inversion=InversionConfig())
    x = [0.3, 0.1, 3.5, -0.2, 0.4, 0.0, 0.05, 0.1, -0.02, 0.0, 2.5, 0.3]
    ref = Helix()(1.0)
    pos.prime(1.0, x, ref, (1.5, -2.0, 6.0))
    pos.step(1.0, x, ref)
    assert pos.last_virtual == pytest.approx((1.5, -2.0, 6.0), abs=1e-12)
    sp = AttitudeSetpoint(0.1, -0.1, math.pi)
    att.prime(1.0, x, sp, (0.2, -0.3, 0.4))
    assert att.step(1.0, x, sp) == pytest.approx((0.2, -0.3, 0.4), abs=1e-12)


@pytest.mark.parametrize("name, overrides", [("lqr", {}), ("fopid", {}), ("rbf_adfobc", {"variant": "paper"}),
                                             ("rbf_adfobc", {"variant": "stable"}),
                                             ("rbf_adfobc", {"variant": "predictor"})])
def test_every_internal_signal_is_in_the_fixed_diagnostics_layout(name, overrides):
    # The nodes publish one layout per loop for a whole run, swaps included: every name a
    # law's internals() returns after a step must be in it (and in the law's own spec).
    from fo_quad_control.contract import REGISTRY, AttitudeSetpoint, diagnostics_layout, make_controllers
    from fo_quad_control.ops.inversion import InversionConfig
    from fo_quad_control.params import NOMINAL
    from fo_quad_msgs.reference import RefSample

    pos, att = make_controllers(name, params=NOMINAL, dt=0.001, inversion=InversionConfig(), overrides=overrides)
    pos.reset()
    att.reset()
    x = [0.1, 0.0, -0.2, 0.0, 0.3, 0.0, 0.01, 0.0, -0.02, 0.0, 0.05, 0.0]
    ref = RefSample(pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), jerk=(0.0, 0.0, 0.0),
                    yaw=0.0, yaw_rate=0.0)
    for k in range(3):
        pos.step(k * 0.001, x, ref)
        att.step(k * 0.001, x, AttitudeSetpoint(0.01, -0.01, 0.0))
    spec = REGISTRY[name]
    got_pos, got_att = set(pos.internals()), set(att.internals())
    assert got_pos and got_att
    assert got_pos <= set(spec.diagnostics[0]) and got_att <= set(spec.diagnostics[1])
    assert got_pos <= set(diagnostics_layout("position")) and got_att <= set(diagnostics_layout("attitude"))
    for loop in ("position", "attitude"):
        lay = diagnostics_layout(loop)
        assert list(lay) == sorted(lay) and {"t", "law", "swap", "active.lqr", "active.fopid"} <= set(lay)


def test_each_law_spec_lists_only_signals_some_configuration_returns():
    # The layout holds no dead column: the union over the variants equals the spec's list.
    from fo_quad_control.contract import REGISTRY, AttitudeSetpoint, make_controllers
    from fo_quad_control.ops.inversion import InversionConfig
    from fo_quad_control.params import NOMINAL
    from fo_quad_msgs.reference import RefSample

    ref = RefSample(pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 0.0), jerk=(0.0, 0.0, 0.0),
                    yaw=0.0, yaw_rate=0.0)
    for name, variants in (("lqr", [{}]), ("fopid", [{}]),
                           ("rbf_adfobc", [{"variant": v} for v in ("paper", "stable", "predictor")])):
        seen = [set(), set()]
        for ov in variants:
            pos, att = make_controllers(name, params=NOMINAL, dt=0.001, inversion=InversionConfig(), overrides=ov)
            pos.reset()
            att.reset()
            pos.step(0.0, [0.0] * 12, ref)
            att.step(0.0, [0.0] * 12, AttitudeSetpoint(0.0, 0.0, 0.0))
            seen[0] |= set(pos.internals())
            seen[1] |= set(att.internals())
        assert seen[0] == set(REGISTRY[name].diagnostics[0]), name
        assert seen[1] == set(REGISTRY[name].diagnostics[1]), name


def test_the_node_table_in_the_docs_names_the_contracts_per_step_topics():
    # docs/node_graph.md opens with a table of what each node subscribes and publishes; its
    # per-step topics must be those of fo_quad_msgs/contract.py (the reference's row once
    # said /clock, though the node steps on odom).
    import re
    from pathlib import Path

    from fo_quad_msgs.contract import TOPICS

    text = (Path(__file__).resolve().parents[1] / "docs" / "node_graph.md").read_text()
    rows = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        m = re.fullmatch(r"`(\w+)`", cells[0]) if len(cells) == 3 else None
        if m:
            rows[m.group(1)] = [set(re.findall(r"`([\w/]+)`", c)) for c in cells[1:]]
    per_step = {t.name for t in TOPICS if t.per_step}
    for node in ("plant", "reference", "position_controller", "attitude_controller"):
        subs, pubs = (names & per_step for names in rows[node])
        assert subs == {t.name for t in TOPICS if t.per_step and node in t.subscribers}, node
        assert pubs == {t.name for t in TOPICS if t.per_step and t.publisher == node}, node
