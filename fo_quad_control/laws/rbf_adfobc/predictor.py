r"""Our delay-robust variant of RBF-ADFOBC (``variant: predictor``): not the paper's law.

It keeps the paper's ingredients (backstepping in both loops, RBF networks for the
unknown terms, mass and inertia estimates, a fractional term, the Eq. 15 inversion) and
arranges them the way the input-delay and backstepping literature does.  Per position
axis ``i`` (state ``p, v``, reference ``p_d, v_d, a_d``), control period ``T``:

1. **Learning observer** (projection, no sigma-modification).  A velocity observer
   :math:`\dot{\hat v} = \hat\rho\, d_i u_1(t-\hat\tau)/m - g\,[i=z] + \hat f_i + L(v - \hat v)`
   with :math:`\hat f_i = W_i^\top S(v)` (``rbf_nodes`` Gaussian nodes on the axis velocity
   plus a bias node) and :math:`\dot W_i = \Gamma S(v)(v - \hat v)`; ``W_i`` is projected
   onto the ball of radius ``weight_radius``.  With :math:`V = r^2/2 + \tilde W^\top\tilde W/(2\Gamma)`,
   :math:`\dot V = -L r^2`.  ``d_i`` is the thrust direction of the measured attitude and
   :math:`\hat\rho = m/\hat m` the mass ratio, adapted by ``gamma_mass`` and projected onto
   ``1/estimate_bounds``.
2. **Delay estimate** (``tau_estimation``).  ``tau_candidates`` copies of the vertical
   observer (bias only), each with one candidate delay evenly on ``[0, tau_max]``, keep the
   energy of their residuals with memory ``tau_memory``.  When the best model stands out
   (contrast ``1 - J_min / J_mean`` above ``tau_contrast``), :math:`\hat\tau` moves at
   ``tau_rate`` toward the parabolic minimum of ``J``; otherwise it holds.  It starts at
   ``tau_hat``; without estimation it stays there.  The controller never reads the plant's
   delay.
3. **Prediction.**  Only the thrust magnitude is delayed, so the vertical state is
   predicted :math:`\hat\tau` ahead by integrating the nominal model (attitude and
   :math:`\hat f_z` held) over the controller's own commands not yet applied.  The window
   sums come from running sums of the command history, so a step costs O(1) for any delay.
   The vertical reference is advanced by the same horizon.
4. **Fractional term** :math:`E = (D^\beta e - e)\,e^{-r t}` (Oustaloup, Caputo start
   ``e - e(0)`` by default) with gain ``frac_gain`` in the virtual control (position axes).
5. **Command-filtered backstepping** (gain ``k_pos`` in both steps):
   :math:`\alpha^0 = -k e + v_d - h E` passes a second-order filter (``filter_pos``,
   ``filter_zeta``) giving :math:`\alpha_c, \dot\alpha_c`; compensated error
   :math:`\bar e = e - \xi_1`, :math:`\dot\xi_1 = -k\xi_1 + (\alpha_c - \alpha^0) + \xi_2`;
   desired acceleration :math:`a = -k(v - \alpha_c) + \dot\alpha_c - \bar e`.
6. **Thrust vector and saturation.**  :math:`A = (a - \hat f + g e_z)/\hat\rho`; its
   vertical part is kept above 0.2 g and its tilt below ``tilt_limit`` (and the scenario's
   ``max_tilt``) by smooth, algebraic saturations, its magnitude below ``u1_max``;
   :math:`\dot\xi_2 = -k\xi_2 + \hat\rho(A_{sat} - A)`.  ``(ux, uy, uz) = m A_{sat}`` go to
   Eq. 15 with the commanded thrust.

The attitude loop runs per axis the same recursion with gain ``k_att``: the setpoint
passes a ``filter_att`` filter that starts at the measured attitude (giving the setpoint
rate and acceleration, no differentiation), the virtual rate another; a rate observer with
its network and an inertia ratio (``gamma_inertia``); the gyroscopic terms of the nominal
model; and, with ``tau_hat_torque > 0``, the same prediction over the torque history.

Every update is explicit at the control period; both loops are the compiled kernels of
:mod:`.predictor_kernel`, so one run is a batch of one, bit for bit.
"""

from __future__ import annotations

import math
from typing import Dict, Sequence

import numpy as np

from fo_quad_control.config import BatchError
from fo_quad_control.contract import AttitudeSetpoint
from fo_quad_control.laws.cascade import CascadePosition
from fo_quad_control.laws.rbf_adfobc import predictor_kernel as K
from fo_quad_control.laws.rbf_adfobc.config import RBFADFOBCConfig
from fo_quad_control.ops.command_filter import filter_coefficients
from fo_quad_control.ops.fractional import Oustaloup
from fo_quad_control.ops.rbf import RBFNet

__all__ = ["PredictorPosition", "PredictorAttitude", "PredictorPositionBatch", "PredictorAttitudeBatch"]


def _same(cfgs, names, what):
    vals = {tuple(getattr(c, n) for n in names) for c in cfgs}
    if len(vals) != 1:
        raise BatchError(f"rbf_adfobc {what} ({', '.join(names)}) differ between runs of one batch")


def _nets(cfgs):
    nodes = cfgs[0].rbf_nodes
    centers = np.zeros((nodes, len(cfgs)))
    w2 = np.ones((nodes, len(cfgs)))
    for r, c in enumerate(cfgs):
        net = RBFNet.evenly(c.rbf_nodes, c.rbf_lo, c.rbf_hi, c.rbf_width)
        centers[:, r] = net.centers
        w2[:, r] = np.asarray(net.widths) ** 2
    return centers, w2


def _rows(names, values: Dict[str, Sequence[float]]) -> np.ndarray:
    return np.array([values[n] for n in names], dtype=float)


class PredictorPositionBatch:
    """Position loop of many runs: ``virtual`` returns (ux, uy, uz) arrays, ``commit`` takes u1."""

    def __init__(self, cfgs: Sequence[RBFADFOBCConfig], params, dt: float, inversion=None):
        cfgs = list(cfgs)
        _same(cfgs, ("rbf_nodes",), "network sizes")
        _same(cfgs, ("fo_n", "fo_wb", "fo_wh"), "Oustaloup settings")
        self.runs = R = len(cfgs)
        self.dt = T = float(dt)
        p = params
        self.m, self.g = p.m, p.g
        max_tilt = math.pi / 2 if inversion is None else inversion.max_tilt
        u1_max = None if inversion is None else inversion.u1_max
        L = int(math.ceil(max(max(c.tau_max, c.tau_hat) for c in cfgs) / T)) + 3
        self.L = L
        fc = [filter_coefficients(c.filter_pos, c.filter_zeta, T) for c in cfgs]
        frac = [c.frac_gain > 0.0 and c.beta != 0.0 for c in cfgs]
        betas = np.array([c.beta if f else 0.0 for c, f in zip(cfgs, frac)])
        c0 = cfgs[0]
        op = Oustaloup(betas, T, channels=R, n=c0.fo_n, wb=c0.fo_wb, wh=c0.fo_wh)
        nmodes = op.res.shape[-1]
        self.fo0 = np.zeros((4, 3, max(nmodes, 1), R))
        for r in range(R):
            self.fo0[1, 0, :nmodes, r] = op.res[r]
            self.fo0[2, 0, :nmodes, r] = op.a[r]
            self.fo0[3, 0, :nmodes, r] = op.g[r]
        lo_hi = [c.estimate_bounds or (1e-6, 1e6) for c in cfgs]
        vals = dict(
            m=[p.m] * R, g=[p.g] * R, T=[T] * R, k=[c.k_pos for c in cfgs],
            f11=[f[0] for f in fc], f12=[f[1] for f in fc], f21=[f[2] for f in fc], f22=[f[3] for f in fc],
            b1=[f[4] for f in fc], b2=[f[5] for f in fc], h=[c.frac_gain for c in cfgs], r=[c.r for c in cfgs],
            frac=[float(f) for f in frac], caputo=[float(c.fo_start == "caputo") for c in cfgs],
            L=[c.observer_pos for c in cfgs], gw=[c.learn_pos for c in cfgs], rw=[c.weight_radius for c in cfgs],
            gm=[c.gamma_mass for c in cfgs], rlo=[1.0 / b[1] for b in lo_hi], rhi=[1.0 / b[0] for b in lo_hi],
            tan_tilt=[math.tan(min(c.tilt_limit, max_tilt, 1.5)) for c in cfgs], az_min=[0.2 * p.g] * R,
            amax=[0.0 if u1_max is None else u1_max / p.m] * R,
            tau_on=[float(c.tau_estimation) for c in cfgs],
            tau_step=[c.tau_max / (c.tau_candidates - 1) for c in cfgs],
            ncand=[c.tau_candidates for c in cfgs], tau_rate=[c.tau_rate for c in cfgs],
            tau_forget=[min(1.0, T / c.tau_memory) for c in cfgs], tau_contrast=[c.tau_contrast for c in cfgs],
            tau_max=[c.tau_max for c in cfgs], nodes=[c.rbf_nodes for c in cfgs], nmodes=[nmodes] * R,
            fo_direct=[float(op.direct[r]) for r in range(R)], ring=[L] * R,
            yaw_fix=[float(c.yaw_correction) for c in cfgs])
        self.yaw_measured = inversion is not None and inversion.yaw_source == "measured"
        self.exact = np.array([c.exact_inversion for c in cfgs])
        self.c = _rows(K.PC_ROWS, vals)
        self.centers, self.w2 = _nets(cfgs)
        self.st0 = np.zeros((len(K.PS_ROWS), R))
        self.st0[K.PS_ROWS.index("rho")] = [1.0 / c.theta2_init_scale for c in cfgs]
        self.st0[K.PS_ROWS.index("tau")] = [c.tau_hat for c in cfgs]
        self.st0[K.PS_ROWS.index("dirz")] = 1.0
        self.st0[K.PS_ROWS.index("cz")] = 1.0
        self.st0[K.PS_ROWS.index("agree")] = [0.0 if c.tau_estimation else 1.0 for c in cfgs]
        self.ncand = max(c.tau_candidates for c in cfgs)
        self.nodes = c0.rbf_nodes
        self.inp = np.zeros((len(K.PI_ROWS), R))
        self.out = np.zeros((len(K.PO_ROWS), R))
        self._S = np.zeros(self.nodes + 1)
        self._u = np.zeros((1, R))
        self.reset()

    def reset(self) -> None:
        """Back to the initial estimates, an empty history (hover thrust before the start)."""
        R, L = self.runs, self.L
        self.st = self.st0.copy()
        self.W = np.zeros((3, self.nodes + 1, R))
        self.fo = self.fo0.copy()
        self.cand = np.zeros((3, self.ncand, R))
        u0 = self.m * self.g
        i = np.arange(-L, 0)
        # channel 0: the thrust u1; channel 1: its expected vertical part (u1 cos(desired tilt))
        self.U = np.full((L, 2, R), u0)
        self.P1 = np.zeros((L, 2, R))
        self.P2 = np.zeros((L, 2, R))
        self.P1[i % L, :, :] = ((i + 1) * u0)[:, None, None]
        self.P2[i % L, :, :] = (u0 * (-i - 1) * (-i) / 2.0)[:, None, None]

    def virtual(self, t: float, x, ref):
        """Virtual controls (ux, uy, uz) [N] of every run, as arrays (the state advances one period)."""
        inp = self.inp
        for row, idx in enumerate((0, 2, 4, 1, 3, 5, 6, 8, 10)):
            inp[row] = x[idx]
        inp[9:12] = np.asarray(ref.pos, dtype=float)[:, None]
        inp[12:15] = np.asarray(ref.vel, dtype=float)[:, None]
        inp[15:18] = np.asarray(ref.acc, dtype=float)[:, None]
        inp[18] = t
        inp[19] = x[10] if self.yaw_measured else ref.yaw    # the yaw Eq. 15 uses
        K.position_step(self.c, self.st, self.W, self.centers, self.w2, self.fo, self.cand, self.U, self.P1,
                        self.P2, inp, self.out, self._S)
        o = self.out
        return o[0].copy(), o[1].copy(), o[2].copy()

    def inversion_attitude(self, x=None):
        """Roll and pitch [rad] of every run that produce the last virtual controls exactly
        (runs with ``exact_inversion`` off: the measured ones in ``x``).
        """
        ph, th = self.out[24].copy(), self.out[25].copy()
        if not self.exact.all():
            ph = np.where(self.exact, ph, x[6])
            th = np.where(self.exact, th, x[8])
        return ph, th

    def commit(self, u1) -> None:
        """The thrust [N] this step commanded (after Eq. 15): appended to the command history."""
        self._u[0] = u1
        K.push(self.U, self.P1, self.P2, self._u[0], self.st[K.PS_ROWS.index("k")] - 1.0, self.L,
               self.st[K.PS_ROWS.index("cz")])

    def internals(self, run: int = 0) -> Dict[str, float]:
        """The last step's diagnostics of one run by name."""
        return {n: float(self.out[i, run]) for i, n in enumerate(K.PO_ROWS) if i >= 3}


class PredictorAttitudeBatch:
    """Attitude loop of many runs: ``step`` returns (u2, u3, u4) arrays."""

    def __init__(self, cfgs: Sequence[RBFADFOBCConfig], params, dt: float):
        cfgs = list(cfgs)
        _same(cfgs, ("rbf_nodes",), "network sizes")
        self.runs = R = len(cfgs)
        T = float(dt)
        p = params
        nd = [int(round(c.tau_hat_torque / T)) for c in cfgs]
        self.L = L = max(nd) + 3
        fc = [filter_coefficients(c.filter_att, c.filter_zeta, T) for c in cfgs]
        fy = [filter_coefficients(c.filter_yaw, c.filter_zeta, T) for c in cfgs]
        fv = [filter_coefficients(c.filter_rate, c.filter_zeta, T) for c in cfgs]
        lo_hi = [c.estimate_bounds or (1e-6, 1e6) for c in cfgs]
        vals = dict(
            I0=[p.Ix] * R, I1=[p.Iy] * R, I2=[p.Iz] * R, gy0=[(p.Iy - p.Iz) / p.Ix] * R,
            gy1=[(p.Iz - p.Ix) / p.Iy] * R, gy2=[(p.Ix - p.Iy) / p.Iz] * R, T=[T] * R, k=[c.k_att for c in cfgs],
            f11=[f[0] for f in fc], f12=[f[1] for f in fc], f21=[f[2] for f in fc], f22=[f[3] for f in fc],
            b1=[f[4] for f in fc], b2=[f[5] for f in fc], wn2=[c.filter_att ** 2 for c in cfgs],
            zw2=[2.0 * c.filter_zeta * c.filter_att for c in cfgs], L=[c.observer_att for c in cfgs],
            gw=[c.learn_att for c in cfgs], rw=[c.weight_radius for c in cfgs], gi=[c.gamma_inertia for c in cfgs],
            rlo=[1.0 / b[1] for b in lo_hi], rhi=[1.0 / b[0] for b in lo_hi], nd=nd,
            nodes=[c.rbf_nodes for c in cfgs], ring=[L] * R,
            yf11=[f[0] for f in fy], yf12=[f[1] for f in fy], yf21=[f[2] for f in fy], yf22=[f[3] for f in fy],
            yb1=[f[4] for f in fy], yb2=[f[5] for f in fy], ywn2=[c.filter_yaw ** 2 for c in cfgs],
            yzw2=[2.0 * c.filter_zeta * c.filter_yaw for c in cfgs],
            vf11=[f[0] for f in fv], vf12=[f[1] for f in fv], vf21=[f[2] for f in fv], vf22=[f[3] for f in fv],
            vb1=[f[4] for f in fv], vb2=[f[5] for f in fv])
        self.c = _rows(K.AC_ROWS, vals)
        self.centers, self.w2 = _nets(cfgs)
        self.st0 = np.zeros((len(K.AS_ROWS), R))
        for n in ("rhoa", "rhob", "rhoc"):
            self.st0[K.AS_ROWS.index(n)] = [1.0 / c.theta2_init_scale for c in cfgs]
        self.nodes = cfgs[0].rbf_nodes
        self.inp = np.zeros((len(K.AI_ROWS), R))
        self.out = np.zeros((len(K.AO_ROWS), R))
        self._S = np.zeros(self.nodes + 1)
        self.reset()

    def reset(self) -> None:
        """Back to the initial estimates and an empty torque history."""
        R, L = self.runs, self.L
        self.st = self.st0.copy()
        self.W = np.zeros((3, self.nodes + 1, R))
        self.U = np.zeros((L, 3, R))
        self.P1 = np.zeros((L, 3, R))
        self.P2 = np.zeros((L, 3, R))

    def step(self, t: float, x, sp):
        """Torques (u2, u3, u4) [N m] of every run, as arrays."""
        inp = self.inp
        for row, idx in enumerate((6, 8, 10, 7, 9, 11)):
            inp[row] = x[idx]
        inp[6], inp[7], inp[8] = sp[0], sp[1], sp[2]
        K.attitude_step(self.c, self.st, self.W, self.centers, self.w2, self.U, self.P1, self.P2, inp, self.out,
                        self._S)
        o = self.out
        return o[0].copy(), o[1].copy(), o[2].copy()

    def internals(self, run: int = 0) -> Dict[str, float]:
        """The last step's diagnostics of one run by name."""
        return {n: float(self.out[i, run]) for i, n in enumerate(K.AO_ROWS) if i >= 3}


class PredictorPosition(CascadePosition):
    """Our variant's position loop (x, y, z) followed by the Eq. 15 inversion (one run)."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float, inversion):
        super().__init__(params, dt, inversion)
        self.cfg = cfg
        self._b = PredictorPositionBatch([cfg], params, self.dt, inversion)

    def _reset(self) -> None:
        self._b.reset()

    def virtual(self, t: float, x: Sequence[float], ref):
        """Virtual controls (ux, uy, uz) [N]."""
        ux, uy, uz = self._b.virtual(t, x, ref)
        return float(ux[0]), float(uy[0]), float(uz[0])

    def inversion_attitude(self, x: Sequence[float]):
        """The roll and pitch that produce this step's force exactly (not the measured ones)."""
        ph, th = self._b.inversion_attitude(x)
        return float(ph[0]), float(th[0])

    def step(self, t: float, x: Sequence[float], ref):
        """One control step; the commanded thrust joins the history the predictor integrates."""
        cmd = super().step(t, x, ref)
        self._b.commit(cmd.u1)
        return cmd

    def internals(self) -> Dict[str, float]:
        """The inversion's signals plus the delay estimate, prediction, errors and estimates."""
        out = super().internals()
        out.update(self._b.internals())
        return out


class PredictorAttitude:
    """Our variant's attitude loop (roll, pitch, yaw), one run."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float):
        self.cfg, self.params, self.dt = cfg, params, float(dt)
        self._b = PredictorAttitudeBatch([cfg], params, self.dt)

    def reset(self) -> None:
        """Back to the initial estimates."""
        self._b.reset()

    def step(self, t: float, x: Sequence[float], sp: AttitudeSetpoint):
        """Torques (u2, u3, u4) [N m]."""
        u = self._b.step(t, x, sp)
        return float(u[0][0]), float(u[1][0]), float(u[2][0])

    def internals(self) -> Dict[str, float]:
        """Attitude errors, learned terms and inertia estimates."""
        return self._b.internals()
