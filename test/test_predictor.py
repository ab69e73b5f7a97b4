"""Our delay-robust variant of RBF-ADFOBC (``variant: predictor``) against independent truths:
the plant's own future state, closed-form filter responses, the projection's bounds, the
true delay, and the baselines on the paper's Table 19 cells."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fo_quad_control.config import ConfigError
from fo_quad_control.laws.rbf_adfobc import RBFADFOBCConfig
from fo_quad_control.laws.rbf_adfobc.predictor import (PredictorAttitude, PredictorAttitudeBatch,
                                                       PredictorPosition, PredictorPositionBatch)
from fo_quad_control.ops.command_filter import CommandFilter, filter_coefficients
from fo_quad_control.params import NOMINAL
from fo_quad_msgs.codec import observe_reference
from fo_quad_msgs.reference import RefSample
from fo_quad_sim.model.plant import Plant
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.model.trajectories import make_trajectory
from fo_quad_sim.run.batch import simulate_many
from fo_quad_sim.run.runner import build_controllers

TABLE19 = [(2.0, 0.05), (2.0, 0.10), (4.0, 0.05), (4.0, 0.10)]


def _closed_loop(sc, steps):
    """Step plant and laws by hand; yield (k, plant, position loop) after each control step."""
    plant = Plant(sc)
    traj = make_trajectory(sc.trajectory, **sc.trajectory_params)
    pos, att = build_controllers(sc)
    pos.reset()
    att.reset()
    ref_yaw = None
    for k in range(steps):
        x = list(plant.x)
        seen = observe_reference(traj(plant.t), ref_yaw)
        ref_yaw = seen.yaw
        cmd = pos.step(plant.t, x, seen)
        tq = att.step(plant.t, x, cmd.setpoint)
        yield k, plant, pos
        assert plant.step([cmd.u1, *tq])


def test_default_variant_is_ours_and_builds_our_loops():
    sc = Scenario(controller="rbf_adfobc")
    pos, att = build_controllers(sc)
    assert isinstance(pos, PredictorPosition) and isinstance(att, PredictorAttitude)
    assert RBFADFOBCConfig().variant == "predictor"


def test_prediction_equals_the_plant_state_tau_later():
    # Nominal plant, no disturbance, tau_hat = tau: a climb to 1 m from rest with the heading
    # already at the reference, so the attitude stays level and the vertical channel is the
    # double integrator the predictor integrates.  Its prediction at step k is the plant's
    # state at step k + tau/dt.
    tau, n = 0.05, 50
    sc = Scenario(controller="rbf_adfobc", trajectory="hover", payload=0.0, tau=tau, initial_yaw=math.pi,
                  duration=2.0, gains={"tau_hat": tau, "tau_estimation": False})
    pred, z, vz = {}, [], []
    for k, plant, pos in _closed_loop(sc, 1500):
        d = pos.internals()
        pred[k] = (d["z_pred"], d["vz_pred"])
        z.append(plant.x[4])
        vz.append(plant.x[5])
        assert plant.x[6] == 0.0 and plant.x[8] == 0.0
    errs = [max(abs(pred[k][0] - z[k + n]), abs(pred[k][1] - vz[k + n])) for k in range(1500 - n)]
    assert max(errs) < 1e-9
    assert max(z) > 0.5            # it did climb: the prediction covered a real manoeuvre
    # With the delay assumed zero the prediction is the measurement, far from the future state.
    sc0 = sc.with_(gains={"tau_hat": 1e-4, "tau_estimation": False})
    off = [abs(pos.internals()["z_pred"] - plant.x[4]) for _, plant, pos in _closed_loop(sc0, 300)]
    assert max(off) == 0.0


@pytest.mark.parametrize("tau", [0.10, 0.30])
def test_delay_estimate_converges_to_the_true_delay(tau):
    # Helix, payload 2, the estimate starts at the default 0.05 s and never sees the plant's delay.
    sc = Scenario(controller="rbf_adfobc", payload=2.0, tau=tau, duration=10.0)
    est = {}
    for k, _plant, pos in _closed_loop(sc, 10000):
        if k % 500 == 0 or k == 9999:
            est[k] = pos.internals()["tau_est"]
    assert est[0] == pytest.approx(0.05, abs=1e-3)
    assert abs(est[2000] - tau) < 0.05 * tau     # within 5 % after 2 s
    assert abs(est[9999] - tau) < 0.01 * tau     # within 1 % after 10 s
    # switched off, it stays where it started
    sc_off = sc.with_(duration=2.0, gains={"tau_estimation": False})
    assert {pos.internals()["tau_est"] for _, _p, pos in _closed_loop(sc_off, 500)} == {0.05}


@pytest.mark.parametrize("wn,zeta", [(40.0, 1.0), (60.0, 0.7)])
def test_command_filter_step_response_is_the_closed_form(wn, zeta):
    dt = 1e-3
    f = CommandFilter(wn, zeta, dt)
    wd = wn * math.sqrt(abs(1 - zeta * zeta))
    for k in range(400):
        t = k * dt
        x1, x2 = f.step(1.0)
        if zeta == 1.0:
            e1, e2 = 1 - (1 + wn * t) * math.exp(-wn * t), wn * wn * t * math.exp(-wn * t)
        else:
            e = math.exp(-zeta * wn * t)
            e1 = 1 - e * (math.cos(wd * t) + zeta * wn / wd * math.sin(wd * t))
            e2 = e * wn * wn / wd * math.sin(wd * t)
        assert x1 == pytest.approx(e1, abs=1e-12) and x2 == pytest.approx(e2, abs=1e-10)


def test_command_filter_ramp_response_and_derivative():
    # A sampled ramp u_k = k dt held over each period is the ramp delayed by dt/2 plus a
    # zero-mean sawtooth of amplitude dt/2 that the filter attenuates: x1 follows
    # t - dt/2 - 2/wn (+ transient), and x2, the filter's derivative output, the ramp's slope 1
    # up to the sawtooth's residue, about (dt/2) wn^2 / (2 pi / dt) = 1.3e-4.
    wn, dt = 40.0, 1e-3
    f = CommandFilter(wn, 1.0, dt)
    for k in range(1000):
        t = k * dt
        x1, x2 = f.step(t)
        s = t - dt / 2
        r1 = s - 2 / wn + (s + 2 / wn) * math.exp(-wn * s)
        r2 = 1 - (1 + wn * s) * math.exp(-wn * s)
        if k > 10:
            assert x1 == pytest.approx(r1, abs=2e-6) and x2 == pytest.approx(r2, abs=2e-4)
    assert x2 == pytest.approx(1.0, abs=2e-4) and x1 == pytest.approx(t - dt / 2 - 2 / wn, abs=1e-6)


def test_command_filter_rejects_bad_settings():
    with pytest.raises(ValueError, match="wn, zeta, dt > 0"):
        filter_coefficients(0.0, 1.0, 1e-3)


_BIG = st.floats(-50.0, 50.0, allow_nan=False)


# (gains without subnormals: a subnormal gain is refused by name)
@settings(max_examples=25, deadline=None)
@given(seq=st.lists(st.tuples(st.lists(_BIG, min_size=12, max_size=12), st.lists(_BIG, min_size=3, max_size=3),
                              st.floats(0.5, 40.0)), min_size=5, max_size=30),
       radius=st.floats(0.1, 3.0), gain=st.floats(0.0, 1e4, allow_subnormal=False))
def test_projection_keeps_every_estimate_inside_its_bounds(seq, radius, gain):
    cfg = RBFADFOBCConfig(weight_radius=radius, learn_pos=gain, learn_att=gain, gamma_mass=gain,
                          gamma_inertia=gain, tau_estimation=True, tau_rate=1e3, tau_max=0.4,
                          estimate_bounds="0.7,1.5", tau_contrast=0.01)
    pos = PredictorPositionBatch([cfg], NOMINAL, 1e-3)
    att = PredictorAttitudeBatch([cfg], NOMINAL, 1e-3)
    for k, (x, p, u1) in enumerate(seq):
        ref = RefSample(tuple(p), (1.0, -2.0, 0.5), (0.0, 3.0, 0.0), (0.0, 0.0, 0.0), math.pi)
        pos.virtual(k * 1e-3, [v / 25.0 if i in (6, 8) else v for i, v in enumerate(x)], ref)
        pos.commit(u1)
        att.step(k * 1e-3, x, (0.3, -0.2, math.pi))
        for W in (pos.W, att.W):
            assert np.all(np.sqrt((W ** 2).sum(axis=1)) <= radius * (1 + 1e-12))
        mass = pos.internals()["mass_est"]
        assert NOMINAL.m * 0.7 * (1 - 1e-12) <= mass <= NOMINAL.m * 1.5 * (1 + 1e-12)
        inertia = att.internals()
        for name, j in (("phi", NOMINAL.Ix), ("theta", NOMINAL.Iy), ("psi", NOMINAL.Iz)):
            assert j * 0.7 * (1 - 1e-12) <= inertia[f"inertia_est_{name}"] <= j * 1.5 * (1 + 1e-12)
        assert 0.0 <= pos.internals()["tau_est"] <= 0.4


@pytest.mark.parametrize("field,value,needle", [
    ("tau_max", -1.0, "rbf_adfobc.tau_max"),
    ("k_pos", 0.0, "rbf_adfobc.k_pos"),
    ("tau_candidates", 1, "rbf_adfobc.tau_candidates"),
    ("tau_estimation", "yes", "rbf_adfobc.tau_estimation must be true or false"),
    ("tau_hat", 0.9, "tau_hat must not exceed tau_max"),
])
def test_bad_predictor_settings_are_rejected_by_name(field, value, needle):
    with pytest.raises(ConfigError, match=needle):
        RBFADFOBCConfig(**{field: value})


@pytest.fixture(scope="module")
def table19():
    cells = TABLE19 + [(0.0, 0.10)]
    runs = [Scenario(controller="rbf_adfobc", payload=d, tau=t) for d, t in cells]
    runs += [Scenario(controller="lqr", payload=d, tau=t) for d, t in cells]
    # round-off: the same cells started 1e-9 m and 2e-9 m off in x
    runs += [Scenario(controller="rbf_adfobc", payload=d, tau=t, initial_position=(k * 1e-9, 0.0, 0.0))
             for d, t in TABLE19 for k in (1, 2)]
    logs = simulate_many(runs)
    n = len(cells)
    out = {}
    for i, c in enumerate(cells):
        out[c] = {"ours": logs[i].summary(), "lqr": logs[n + i].summary()}
    for i, c in enumerate(TABLE19):
        out[c]["offset"] = [logs[2 * n + 2 * i + j].summary()["rmse"] for j in (0, 1)]
    return out


@pytest.mark.slow
def test_stable_on_grid_d_and_the_delayed_cell_without_payload(table19):
    for cell, r in table19.items():
        assert r["ours"]["stable"], (cell, r["ours"]["cause"])
        assert r["ours"]["rmse"] < 0.5, cell


@pytest.mark.slow
def test_beats_lqr_on_table19_cells_beyond_round_off(table19):
    for cell in ((2.0, 0.10), (4.0, 0.10)):
        r = table19[cell]
        ours, lqr = r["ours"]["rmse"], r["lqr"]["rmse"]
        spread = max(abs(v - ours) for v in r["offset"])
        assert spread < 1e-6 * ours                  # not chaotic: digits that mean something
        assert lqr - ours > 0.05 * lqr > 1e3 * spread
    # control effort: no more thrust or torque RMS than LQR on any grid-D cell
    for cell in TABLE19:
        u, v = table19[cell]["ours"]["u_rms"], table19[cell]["lqr"]["u_rms"]
        assert u[0] < v[0] and u[1] < v[1] and u[2] < v[2], cell


@pytest.mark.slow
@pytest.mark.parametrize("factor", [0.7, 1.3])
def test_plant_mismatch_of_30_percent(factor):
    p = NOMINAL
    plant = {"m": p.m * factor, "Ix": p.Ix * factor, "Iy": p.Iy * factor, "Iz": p.Iz * factor}
    cells = [(2.0, 0.05), (4.0, 0.10)]
    logs = simulate_many([Scenario(controller=c, payload=d, tau=t, plant=plant)
                          for c in ("rbf_adfobc", "lqr") for d, t in cells])
    # LQR diverges on the lighter vehicle at tau = 0.10 (fo-quad variants mismatch)
    lqr_diverges = {(0.7, (4.0, 0.10))}
    for i, cell in enumerate(cells):
        ours, lqr = logs[i].summary(), logs[len(cells) + i].summary()
        assert ours["stable"], (cell, ours["cause"])
        if (factor, cell) in lqr_diverges:
            assert not lqr["stable"]
        else:
            assert lqr["stable"] and ours["rmse"] < lqr["rmse"], cell


def test_shipped_yaml_spells_out_every_parameter_at_its_default():
    from dataclasses import fields
    from pathlib import Path

    import yaml

    from fo_quad_msgs.params import spec_of

    path = Path(__file__).resolve().parents[1] / "config" / "rbf_adfobc_predictor.yaml"
    gains = yaml.safe_load(path.read_text())["scenario"]["gains"]
    assert RBFADFOBCConfig.from_dict(gains) == RBFADFOBCConfig()
    own = {f.name for f in fields(RBFADFOBCConfig) if spec_of(f).doc.startswith("predictor:")}
    shared = {"variant", "tau_hat", "tilt_limit", "estimate_bounds", "theta2_init_scale", "r", "fo_start",
              "fo_n", "fo_wb", "fo_wh", "rbf_nodes", "rbf_lo", "rbf_hi", "rbf_width"}
    assert len(own) >= 20 and own | shared <= set(gains)


@pytest.mark.slow
def test_torque_prediction_holds_a_delay_on_every_channel():
    # tau = 0.04 s on u1..u4 (not the paper's setting): without predicting over its torque
    # history the attitude loop diverges, and so does LQR; with tau_hat_torque = tau it flies.
    base = dict(controller="rbf_adfobc", payload=2.0, tau=0.04, delay_channels=(1, 2, 3, 4))
    logs = simulate_many([Scenario(**base), Scenario(**base, gains={"tau_hat_torque": 0.04}),
                          Scenario(**dict(base, controller="lqr"))])
    without, with_, lqr = (lg.summary() for lg in logs)
    assert not without["stable"] and not lqr["stable"]
    assert with_["stable"] and with_["rmse"] < 0.75
