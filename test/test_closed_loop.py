"""Baselines in closed loop against Table 19 (the conventions of docs/findings.md)."""

import math

import numpy as np
import pytest

from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.run.runner import simulate
from fo_quad_sim.study.paper import TABLE19_RMSE

# LQR starts from yaw 0, FOPID from yaw pi (docs/findings.md); both invert with the desired yaw.
START_YAW = {"lqr": 0.0, "fopid": math.pi}


def _rmse(run_cache, controller, payload, tau):
    log = run_cache(controller=controller, payload=payload, tau=tau, initial_yaw=START_YAW[controller])
    assert log.stable, log.cause
    return log.metrics()["rmse"]


@pytest.mark.parametrize("payload,tau", [(2.0, 0.05), (4.0, 0.05)])
def test_lqr_table19_within_5_percent(run_cache, payload, tau):
    ours = _rmse(run_cache, "lqr", payload, tau)
    assert ours == pytest.approx(TABLE19_RMSE["lqr"][(payload, tau)], rel=0.05)


@pytest.mark.parametrize("payload,tau", [(2.0, 0.05), (2.0, 0.10), (4.0, 0.05), (4.0, 0.10)])
def test_fopid_table19_within_5_percent(run_cache, payload, tau):
    ours = _rmse(run_cache, "fopid", payload, tau)
    assert ours == pytest.approx(TABLE19_RMSE["fopid"][(payload, tau)], rel=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("payload", [2.0, 4.0])
def test_lqr_delay_cliff(run_cache, payload):
    taus = (0.05, 0.10, 0.11, 0.115, 0.117)
    r = [_rmse(run_cache, "lqr", payload, tau) for tau in taus]
    assert r == sorted(r), f"RMSE must grow with the delay: {dict(zip(taus, r))}"
    assert r[-1] > 2.0 * r[1], "RMSE must rise steeply between 0.10 and 0.12 s"
    for tau in (0.12, 0.13):
        log = run_cache(controller="lqr", payload=payload, tau=tau, initial_yaw=0.0)
        assert not log.stable
        assert log.cause.startswith("position beyond 100.0 m at t=")   # divergence, detected by the bound
        assert log.summary()["rmse"] is None
        assert np.all(np.isfinite(log.x)), "an unstable run keeps only finite rows"


def test_unstable_run_ends_early_not_crash():
    # A tiny divergence bound makes the helix itself "diverge": the run stops at once.
    log = simulate(Scenario(controller="lqr", duration=5.0, divergence_bound=1.0))
    assert not log.stable and log.fail_step is not None
    assert len(log.t) == log.fail_step < 5000
    assert log.metrics()["rmse"] == math.inf


def test_runs_are_deterministic():
    sc = Scenario(controller="fopid", duration=2.0)
    a, b = simulate(sc), simulate(sc)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)


def test_control_period_coarser_than_plant_step_holds_commands():
    log = simulate(Scenario(controller="lqr", duration=1.0, dt=0.0005, control_dt=0.001, tau=0.0))
    assert log.stable
    # Commands change only on control steps (every second plant step).
    assert np.array_equal(log.u[0::2], log.u[1::2])


def test_parameter_mismatch_changes_the_plant_only():
    base = simulate(Scenario(controller="lqr", duration=3.0))
    heavy = simulate(Scenario(controller="lqr", duration=3.0, plant={"m": 0.6}))
    assert heavy.stable
    assert np.array_equal(base.u[0], heavy.u[0])  # same controller, same first command
    assert not np.allclose(base.x[-1], heavy.x[-1])
