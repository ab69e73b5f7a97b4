"""RBF-ADFOBC: laws against independent write-ups, the compensator's derivation, adaptive
signs, stability on the paper's grids, and 1 kHz against the fine step."""

import math

import numpy as np
import pytest

from fo_quad_control.laws.rbf_adfobc import Channel, RBFADFOBCConfig
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.run.runner import simulate

M = 0.53
BETAS_A = (-0.9, -0.5, -0.1, 0.0, 0.1, 0.5)


def _sts(x, centers=(-2.0, -1.0, 0.0, 1.0, 2.0), eta=2.0):
    return sum(math.exp(-((x - c) ** 2) / eta ** 2) ** 2 for c in centers)


class IntegerOrderABC:
    """Integer-order adaptive backstepping for one position channel, as docs/rbf_adfobc_reproduction.md writes it
    section 3 with the fractional term removed (written here, not imported)."""

    def __init__(self, dt, tau_hat=0.05, lam=2.0, leak=20.0, lo=0.5, hi=2.0, n_sub=10):
        self.dt, self.tau, self.lam, self.leak, self.lo, self.hi, self.n = dt, tau_hat, lam, leak, lo, hi, n_sub
        self.y1 = self.y2 = self.t1 = self.t3 = 0.0
        self.t2 = M

    def _alg(self, p, v, pd, vd):
        z1 = p - pd - self.y1
        alpha = -6.5 * z1 - (z1 / 10.0) * self.t1 * _sts(self.y1)
        z2 = v - alpha - vd + self.tau / (2 * M) * self.y2
        q = -6.5 * z2 - (z2 / 10.0) * self.t3 * _sts(alpha)
        return z1, alpha, z2, q

    def step(self, p, v, pd, vd):
        z1, alpha, z2, q = self._alg(p, v, pd, vd)
        u = self.t2 * q
        h = self.dt / self.n
        for i in range(self.n):
            if i:
                z1, alpha, z2, q = self._alg(p, v, pd, vd)
            uc = self.t2 * q
            d1 = 10 * (z1 * z1 / 10.0) * _sts(self.y1) - 10 * self.t1
            d2 = -10 * z2 * q - 10 * self.t2
            d3 = 10 * (z2 * z2 / 10.0) * _sts(alpha) - 10 * self.t3
            dy1 = -(self.tau / (2 * M)) * self.y2 - (self.lam * self.tau / 2 + self.leak) * self.y1
            dy2 = -(2 / self.tau) * self.y2 + (4 / self.tau) * uc
            self.y1 += h * dy1
            self.y2 += h * dy2
            self.t1 += h * d1
            self.t2 = min(max(self.t2 + h * d2, self.lo * M), self.hi * M)
            self.t3 += h * d3
        return u


def test_beta_zero_is_integer_order_backstepping():
    cfg = RBFADFOBCConfig(beta=0.0, variant="stable")
    ch = Channel(cfg, M, "pos", 1e-3)
    ref = IntegerOrderABC(1e-3)
    rng = np.random.default_rng(3)
    for k in range(400):
        t = k * 1e-3
        p, v = math.sin(t) + 0.3 * rng.normal(), math.cos(t) + 0.3 * rng.normal()
        pd, vd = 4 * math.sin(0.5 * t), 2 * math.cos(0.5 * t)
        u = ch.step(t, p, v, pd, vd, dbeta=123.0)  # D^beta input is ignored at beta = 0
        assert ch.last["E"] == 0.0
        assert u == pytest.approx(ref.step(p, v, pd, vd), rel=1e-12, abs=1e-12)


def test_beta_zero_fractional_term_zero_in_closed_loop():
    log_sc = Scenario(controller="rbf_adfobc", beta=0.0, duration=0.5, tau=0.0, gains={"variant": "stable"})
    from fo_quad_sim.run.runner import build_controllers
    pos, att = build_controllers(log_sc)
    assert pos.loop.op is None and att.loop.op is None  # no filter at all
    simulate(log_sc)


def test_compensator_cancels_the_pade_delay():
    # Plant: m xdd = u(t - tau) + m d1 with u(t - tau) replaced by its Pade approximant
    # xi - u, xi' = -(2/tau) xi + (4/tau) u.  With tau_hat = tau the compensator's y2 is xi
    # and z2' = u/m + d1 - alpha1' - xdd_d (the paper's Section 3).
    dt, tau, d1 = 1e-4, 0.05, 0.7
    cfg = RBFADFOBCConfig(beta=0.5, tau_hat=tau, substeps=1, y1_leak=0.0, estimate_bounds="none", variant="stable")
    ch = Channel(cfg, M, "pos", dt)
    from fo_quad_control.ops.fractional import Oustaloup
    op = Oustaloup(0.5, dt)
    x, v, xi = 0.3, 0.0, 0.0
    rows = []
    for k in range(3000):
        t = k * dt
        pd, vd, ad = 4 * math.sin(0.5 * t), 2 * math.cos(0.5 * t), -math.sin(0.5 * t)
        db = op.step([ch.fractional_input(x, pd)])[0]
        u = ch.step(t, x, v, pd, vd, db)
        rows.append((ch.last["z2"], ch.last["alpha"], u, ad))
        acc = (xi - u) / M + d1
        xi += dt * (-(2 / tau) * xi + (4 / tau) * u)
        x, v = x + dt * v, v + dt * acc
    rows = np.array(rows)
    z2dot = np.diff(rows[:, 0]) / dt
    adot = np.diff(rows[:, 1]) / dt
    predicted = rows[:-1, 2] / M + d1 - adot - rows[:-1, 3]
    err = np.abs(z2dot - predicted)
    assert np.max(err[10:]) < 1e-3 * (1 + np.max(np.abs(z2dot)))


@pytest.mark.parametrize("kind", ["pos", "z", "att"])
def test_adaptive_law_signs(kind):
    cfg = RBFADFOBCConfig(beta=0.0, substeps=1, compensator=False, estimate_bounds="none", variant="stable")
    J = 0.0062 if kind == "att" else M
    ch = Channel(cfg, J, kind, 1e-4)
    ch.reset(theta_y=0.0, theta_z=0.0)
    # A constant error: position 1 m short of the reference, at rest; a positive rate product.
    coupling = 2.0
    th = (ch.th1, ch.th2, ch.th3, ch.th2y, ch.th2z)
    ch.step(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, coupling)
    z1, z2, q = ch.last["z1"], ch.last["z2"], ch.last["Q"]
    assert z1 == -1.0
    d = [a - b for a, b in zip((ch.th1, ch.th2, ch.th3, ch.th2y, ch.th2z), th)]
    h = 1e-4
    # theta1' = gamma b z1^2/(2a) S^T S - nu theta1 > 0 from 0: the network weight grows.
    assert d[0] > 0 and d[0] == pytest.approx(h * 10 * (z1 * z1 / 10) * _sts(0.0), rel=1e-12)
    # theta2' = -gamma z2 Q - nu theta2 (z channel: Q + g): the sign Eq. 39 needs.
    forcing = q + (9.8 if kind == "z" else 0.0)
    assert d[1] == pytest.approx(h * (-10 * z2 * forcing - 10 * th[1]), rel=1e-12)
    assert d[2] >= 0
    if kind == "att":
        # theta2y' = +gamma z2 xdot10 xdot12, theta2z' = -gamma z2 xdot10 xdot12.
        assert d[3] == pytest.approx(h * 10 * z2 * coupling, rel=1e-12)
        assert d[4] == pytest.approx(-h * 10 * z2 * coupling, rel=1e-12)
        assert math.copysign(1, d[3]) == -math.copysign(1, d[4])


@pytest.fixture(scope="module")
def grid_results():
    from fo_quad_sim.run.batch import simulate_many

    st = {"variant": "stable"}
    cells = [(pl, 0.0, b, st) for pl in (0.0, 2.0, 4.0, 6.0) for b in BETAS_A]
    cells += [(pl, tau, 0.5, st) for pl in (2.0, 4.0) for tau in (0.05, 0.10)]
    cells += [(2.0, 0.05, 0.9, st), (0.0, 0.0, 0.5, {"variant": "paper"})]
    logs = simulate_many([Scenario(controller="rbf_adfobc", beta=b, payload=pl, tau=tau, gains=g)
                          for pl, tau, b, g in cells])
    return {(pl, tau, b, g.get("variant", "stable")): lg.summary() for (pl, tau, b, g), lg in zip(cells, logs)}


@pytest.mark.slow
def test_stable_variant_is_stable_on_grid_a_and_table19(grid_results):
    for pl in (0.0, 2.0, 4.0, 6.0):
        for b in BETAS_A:
            s = grid_results[(pl, 0.0, b, "stable")]
            assert s["stable"], (pl, b, s["cause"])
            assert s["rmse"] < 3.0
    # Under delay the law is chaotic (docs/rbf_adfobc_reproduction.md, "Round-off"): a 1e-9 m
    # change of the start moves these RMSEs in the second digit and flips (4, 0.05) between
    # stable and unstable, so only the robust cell is asserted.
    s = grid_results[(2.0, 0.05, 0.5, "stable")]
    assert s["stable"] and s["rmse"] < 1.0


@pytest.mark.slow
def test_diverging_runs_end_early_and_are_marked(grid_results):
    for key in ((2.0, 0.05, 0.9, "stable"), (0.0, 0.0, 0.5, "paper")):
        s = grid_results[key]
        if not s["stable"]:
            assert s["rmse"] is None and s["fail_step"] is not None and s["steps"] < 30000
            assert s["cause"]
    # The literal law, as written, does not survive the paper's first scenario.
    assert not grid_results[(0.0, 0.0, 0.5, "paper")]["stable"]


@pytest.mark.slow
def test_one_kilohertz_matches_fine_step():
    # 1 kHz control with 10 internal substeps against a 0.1 ms controller and plant.
    base = dict(controller="rbf_adfobc", beta=0.5, payload=2.0, tau=0.0, duration=5.0, window=(0.0, 5.0))
    coarse = simulate(Scenario(gains={"variant": "stable"}, **base)).summary()
    fine = simulate(Scenario(dt=1e-4, control_dt=1e-4, gains={"substeps": 1, "variant": "stable"}, **base)).summary()
    assert coarse["stable"] and fine["stable"]
    assert coarse["rmse"] == pytest.approx(fine["rmse"], rel=0.05)
