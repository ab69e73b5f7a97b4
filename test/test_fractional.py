"""Fractional operators against s^beta and closed-form fractional derivatives."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.special import gamma

from fo_quad_control.ops.fractional import GrunwaldLetnikov, Oustaloup, oustaloup_modes

BETAS = [-0.9, -0.6861, -0.5, -0.1, 0.1, 0.1786, 0.5, 0.9]
DT = 1e-3


@pytest.mark.parametrize("beta", BETAS)
def test_frequency_response_matches_s_beta_inside_band(beta):
    # Inside [1e-2, 1e2] rad/s (two decades in from each band edge) the discrete
    # N = 5 filter matches (j w)^beta to 0.05 dB in magnitude and 6 degrees in phase;
    # in the central decades [1e-1, 1e1] to 0.05 dB and 1 degree.
    op = Oustaloup(beta, DT)
    for lo, hi, phase_tol in ((1e-2, 1e2, 6.0), (1e-1, 1e1, 1.0)):
        w = np.logspace(math.log10(lo), math.log10(hi), 120)
        h = op.frequency_response(w)[0]
        ratio = h / (1j * w) ** beta
        assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 0.05
        assert np.max(np.abs(np.degrees(np.angle(ratio)))) < phase_tol


def test_zero_order_is_identity():
    op = Oustaloup(0.0, DT, channels=3)
    rng = np.random.default_rng(1)
    for _ in range(50):
        u = rng.normal(size=3) * 10
        assert np.array_equal(op.step(u), u)
    assert oustaloup_modes(0.0)[1].size == 0
    gl = GrunwaldLetnikov(0.0, DT, 10)
    u = rng.normal(size=20)
    assert np.array_equal(gl.simulate(u), u)


def _caputo_sin(beta, t):
    """Caputo D^beta sin at t by quadrature of the defining integral (independent truth)."""
    if beta > 0:
        return quad(np.cos, 0, t, weight="alg", wvar=(0, -beta))[0] / gamma(1 - beta)
    return quad(np.sin, 0, t, weight="alg", wvar=(0, -beta - 1))[0] / gamma(-beta)


@pytest.mark.parametrize("beta", [-0.9, -0.5, 0.5, 0.9])
def test_operators_agree_with_closed_forms(beta):
    t = np.arange(0, 10, DT)
    sel = np.arange(1000, 10000, 500)  # 1 s .. 9.5 s
    ramp = t ** (1 - beta) / gamma(2 - beta)  # D^beta t
    for u, exact in ((t, ramp[sel]), (np.sin(t), np.array([_caputo_sin(beta, t[i]) for i in sel]))):
        ou = Oustaloup(beta, DT).simulate(u)[sel]
        gl = GrunwaldLetnikov(beta, DT, memory=20_000).simulate(u)[sel]
        scale = np.maximum(np.abs(exact), 0.5)
        assert np.max(np.abs(ou - exact) / scale) < 0.01, "Oustaloup off the closed form"
        assert np.max(np.abs(gl - exact) / scale) < 0.002, "Grunwald-Letnikov off the closed form"
        assert np.max(np.abs(ou - gl) / scale) < 0.01


def test_vectorized_channels_match_single_channel():
    betas = [-0.5, 0.0, 0.5]
    multi = Oustaloup(betas, DT, channels=3)
    singles = [Oustaloup(b, DT) for b in betas]
    rng = np.random.default_rng(2)
    for _ in range(200):
        u = rng.normal(size=3)
        y = multi.step(u)
        for i, s in enumerate(singles):
            assert y[i] == pytest.approx(s.step(u[i])[0], abs=1e-12)


def test_bad_order_rejected():
    for beta in (-1.0, 1.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="beta"):
            Oustaloup(beta, DT)
    with pytest.raises(ValueError, match="dt"):
        Oustaloup(0.5, 0.0)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(beta=st.floats(-0.95, 0.95).filter(lambda b: abs(b) > 1e-3),
       a=st.floats(-5, 5), b=st.floats(-5, 5), seed=st.integers(0, 2 ** 16))
def test_linearity(beta, a, b, seed):
    rng = np.random.default_rng(seed)
    u, v = rng.normal(size=(2, 300))
    op = Oustaloup(beta, DT)
    lhs = op.simulate(a * u + b * v)
    rhs = a * op.simulate(u) + b * op.simulate(v)
    scale = 1.0 + np.max(np.abs(lhs))
    assert np.max(np.abs(lhs - rhs)) <= 1e-9 * scale
