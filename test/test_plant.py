"""Plant model (Eq. 11) and RK4 against closed forms."""

import math

import numpy as np
import pytest

from fo_quad_control.params import NOMINAL, QuadParams
from fo_quad_sim.model.dynamics import derivatives, rk4_step

P = NOMINAL


def test_hover_holds_position():
    x = [1.0, 0, -2.0, 0, 3.0, 0, 0, 0, 0, 0, math.pi, 0]
    u = [P.m * P.g, 0, 0, 0]
    for _ in range(5000):
        x = rk4_step(x, u, [0] * 6, P, 1e-3)
    assert x == pytest.approx([1.0, 0, -2.0, 0, 3.0, 0, 0, 0, 0, 0, math.pi, 0], abs=1e-12)


@pytest.mark.parametrize("d3", [0.0, 2.0, 6.0])
def test_free_fall_matches_closed_form(d3):
    x = [0.0] * 12
    h, n = 1e-3, 2000
    for _ in range(n):
        x = rk4_step(x, [0, 0, 0, 0], [0, 0, d3, 0, 0, 0], P, h)
    t = n * h
    assert x[4] == pytest.approx((-P.g + d3) * t * t / 2, abs=1e-10)
    assert x[5] == pytest.approx((-P.g + d3) * t, abs=1e-10)
    assert x[0] == 0 and x[2] == 0


def test_yaw_coupling_vanishes_with_two_rates_zero():
    p = QuadParams(Ix=0.01, Iy=0.02, Iz=0.04)
    for rates in [(1.5, 0, 0), (0, -2.0, 0), (0, 0, 3.0)]:
        x = [0] * 12
        x[7], x[9], x[11] = rates
        f = derivatives(x, [0, 0, 0, 0], [0] * 6, p)
        assert f[7] == 0 and f[9] == 0 and f[11] == 0
    x = [0] * 12
    x[7], x[9], x[11] = 1.0, 2.0, 3.0
    f = derivatives(x, [0, 0.1, 0.2, 0.3], [0] * 6, p)
    assert f[7] == pytest.approx((0.02 - 0.04) / 0.01 * 6 + 0.1 / 0.01)
    assert f[9] == pytest.approx((0.04 - 0.01) / 0.02 * 3 + 0.2 / 0.02)
    assert f[11] == pytest.approx((0.01 - 0.02) / 0.04 * 2 + 0.3 / 0.04)


def test_thrust_direction_matches_rotation_matrix():
    # The translational terms of Eq. 11 are R(psi, theta, phi) e_z u1/m (ZYX Euler).
    rng = np.random.default_rng(0)
    for _ in range(20):
        phi, theta, psi = rng.uniform(-1, 1, 3)
        cz, sz = math.cos(psi), math.sin(psi)
        cy, sy = math.cos(theta), math.sin(theta)
        cx, sx = math.cos(phi), math.sin(phi)
        rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        acc = rz @ ry @ rx @ np.array([0, 0, 1.0]) * 2.0 / P.m - np.array([0, 0, P.g])
        x = [0] * 12
        x[6], x[8], x[10] = phi, theta, psi
        f = derivatives(x, [2.0, 0, 0, 0], [0] * 6, P)
        assert [f[1], f[3], f[5]] == pytest.approx(list(acc), abs=1e-12)


def test_vectorized_derivatives_match_scalar():
    rng = np.random.default_rng(3)
    xs = rng.normal(size=(12, 5))
    us = rng.normal(size=(4, 5))
    fv = derivatives(list(xs), list(us), [0.1] * 6, P, np)
    for j in range(5):
        fs = derivatives(list(xs[:, j]), list(us[:, j]), [0.1] * 6, P)
        assert [float(v[j]) for v in fv] == pytest.approx(fs, rel=1e-12, abs=1e-12)


def test_bad_params():
    with pytest.raises(ValueError, match="QuadParams.m"):
        QuadParams(m=-1.0)


def test_huge_input_marks_failure_not_crash():
    from fo_quad_sim.model.plant import Plant
    from fo_quad_sim.model.scenario import Scenario

    pl = Plant(Scenario(tau=0.0))
    assert not pl.step([1e308, 1e308, 0.0, 0.0])
    assert pl.failure and "non-finite" in pl.failure


@pytest.mark.parametrize("axis", [1, 2, 3])
def test_a_vehicle_spun_up_by_runaway_torque_is_diverged(axis):
    # A runaway torque spins the vehicle up while its position stays put: finite state, inside
    # the position bound, yet no flight.  The rate bound ends it, in the batch runner alike.
    from fo_quad_sim.model.plant import RATE_BOUND, Plant
    from fo_quad_sim.model.scenario import Scenario

    pl = Plant(Scenario(tau=0.0, payload=0.0))
    u = [P.m * P.g, 0.0, 0.0, 0.0]
    u[axis] = 50.0
    inertia = (P.Ix, P.Iy, P.Iz)[axis - 1]
    steps = 0
    while pl.step(u):
        steps += 1
        assert steps < 1000
    rate = abs(pl.x[5 + 2 * axis])
    assert rate > RATE_BOUND and "angular rate beyond 1000 rad/s" in pl.failure
    assert max(abs(pl.x[0]), abs(pl.x[2]), abs(pl.x[4])) < 1.0 and all(math.isfinite(v) for v in pl.x)
    # rate grows by about u/I per second (the gyroscopic terms vanish with one axis spinning)
    assert steps + 1 == pytest.approx(RATE_BOUND / (50.0 / inertia) / 1e-3, abs=2)


def test_the_scenario_seed_seeds_the_gusts_without_their_own():
    # A gust without a seed of its own takes the scenario's, not seed 0.
    from fo_quad_sim.model.disturbances import make_disturbance
    from fo_quad_sim.model.plant import Plant
    from fo_quad_sim.model.scenario import Scenario

    gusts = ({"kind": "gust", "channel": 1, "rms": 1.0}, {"kind": "gust", "channel": 2, "rms": 1.0},
             {"kind": "gust", "channel": 3, "rms": 1.0, "seed": 42})
    ts = np.linspace(0.0, 20.0, 201)

    def d(seed):
        dist = Plant(Scenario(payload=0.0, disturbances=gusts, seed=seed)).dist
        return np.array([dist(t)[:3] for t in ts])

    def gust(seed, channel):
        g = make_disturbance({"kind": "gust", "channel": channel, "rms": 1.0, "seed": seed})
        return np.array([g(t) for t in ts])

    for seed in (0, 7):
        got = d(seed)
        np.testing.assert_array_equal(got[:, 0], gust(seed, 1))        # the i-th gets seed + i
        np.testing.assert_array_equal(got[:, 1], gust(seed + 1, 2))
        np.testing.assert_array_equal(got[:, 2], gust(42, 3))          # its own seed wins
    assert np.max(np.abs(d(0)[:, 0] - d(7)[:, 0])) > 0.1
