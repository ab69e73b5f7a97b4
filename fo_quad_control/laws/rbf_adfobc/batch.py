"""RBF-ADFOBC loops of many runs at once, on the compiled kernel.

A single run is a batch of one (:mod:`.loops`), so element ``[channel, run]`` of a
batch equals that run alone, bit for bit.
"""

from __future__ import annotations

import math
from typing import Dict, Sequence

import numpy as np

from fo_quad_control.config import BatchError
from fo_quad_control.laws.cascade import SetpointRate
from fo_quad_control.laws.rbf_adfobc.config import RBFADFOBCConfig
from fo_quad_control.laws.rbf_adfobc.kernel import C_ROWS, OUT_ROWS, step_kernel, warm_up
from fo_quad_control.ops.fractional import Oustaloup
from fo_quad_control.ops.rbf import RBFNet

__all__ = ["Channel", "RBFBatchLoop", "RBFPositionBatch", "RBFAttitudeBatch"]


def _consts(cfg: RBFADFOBCConfig, inertia: float, kind: str, g: float, dt: float, theta_yz=(0.0, 0.0)) -> dict:
    """The kernel's constants (:data:`~fo_quad_control.laws.rbf_adfobc.kernel.C_ROWS`) of one channel."""
    c = cfg
    J = float(inertia)
    hb1, hb2 = c.b1 / (2 * c.a1), c.b2 / (2 * c.a2)
    grav = g if (kind == "z" and c.gravity_ff) else 0.0          # gravity in u and in theta2'
    bounded = c.estimate_bounds is not None
    lo, hi = c.estimate_bounds if bounded else (0.0, 0.0)
    ny, nz = abs(theta_yz[0]), abs(theta_yz[1])
    return dict(
        J=J, nc1=-(c.c1 + 1.5), nc2=-(c.c2 + 1.5), hb1=hb1, hb2=hb2, g1=c.gamma1 * hb1, g3=c.gamma3 * hb2,
        nu1=c.nu1, nu2=c.nu2, nu3=c.nu3, gamma2=c.gamma2, ng2=-c.gamma2, h=c.h, eps=c.eps, tau_hat=c.tau_hat,
        tc=c.tau_hat / (2.0 * J), leak=c.lam * c.tau_hat / 2 + c.y1_leak, m2t=-2.0 / c.tau_hat,
        p4t=4.0 / c.tau_hat, gz=grav, gc=0.0 if c.gravity_free_compensator else grav,
        lo2=lo * J, hi2=hi * J, loy=lo * ny, hiy=hi * ny, loz=lo * nz, hiz=hi * nz,
        compensator=float(bool(c.compensator)), nominal_coords=float(bool(c.nominal_coords)),
        rho_term=float(bool(c.rho_term)), bounded=float(bounded), nodes=float(c.rbf_nodes),
        substeps=float(c.substeps), hstep=float(dt) / c.substeps)


_WARM = []


def _warm() -> None:
    """Compile (or load) the kernel when the first law is built, not on its first control step."""
    if not _WARM:
        warm_up()
        _WARM.append(True)


class _Bank:
    """The law for ``channels x runs`` elements; ``grid[channel][run]`` is each element's config.

    State and inputs are arrays of shape (channels, runs); :func:`rbf_kernel.step_kernel`
    does the arithmetic element by element, so one run alone and the same run inside a
    batch get the same numbers.
    """

    def __init__(self, grid, inertias, kinds, dt: float, g: float, fractional: bool, extra):
        C, R = len(grid), len(grid[0])
        self.shape = (C, R)
        rows = [[_consts(cf, j, kd, g, dt, e) for cf in row] for row, j, kd, e in zip(grid, inertias, kinds, extra)]
        self.c = np.array([[[r[name] for r in row] for row in rows] for name in C_ROWS], dtype=float)
        nodes = max(cf.rbf_nodes for row in grid for cf in row)
        self.centers = np.zeros((nodes, C, R))
        self.w2 = np.ones((nodes, C, R))
        for ci, row in enumerate(grid):
            for ri, cf in enumerate(row):
                net = RBFNet.evenly(cf.rbf_nodes, cf.rbf_lo, cf.rbf_hi, cf.rbf_width)
                self.centers[:len(net.centers), ci, ri] = net.centers
                self.w2[:len(net.widths), ci, ri] = [w * w for w in net.widths]
        self.r = np.array([[cf.r for cf in row] for row in grid], dtype=float)
        self.frac = np.array([[fractional and cf.beta != 0.0 for cf in row] for row in grid])
        self.caputo = np.array([[cf.fo_start == "caputo" for cf in row] for row in grid])
        self.beta = np.array([[cf.beta for cf in row] for row in grid], dtype=float)
        self.init = np.zeros((7, C, R))
        for ci, (row, j, e) in enumerate(zip(grid, inertias, extra)):
            for ri, cf in enumerate(row):
                self.init[2:, ci, ri] = (cf.theta1_init, j * cf.theta2_init_scale, cf.theta3_init, e[0], e[1])
        M = C * R
        self._c2 = self.c.reshape(len(C_ROWS), M)
        self._cen2, self._w22 = self.centers.reshape(nodes, M), self.w2.reshape(nodes, M)
        self._held = np.empty((4, C, R))
        self._out = np.empty((len(OUT_ROWS), C, R))
        _warm()
        self.reset()

    def reset(self) -> None:
        self.st = self.init.copy()
        self.dz = np.zeros(self.shape)

    def step(self, t: float, e0, vv, dbeta, cp) -> np.ndarray:
        """Outputs (``OUT_ROWS``, channels, runs) of this step; the state advances one period."""
        with np.errstate(all="ignore"):
            dz = np.where(self.frac, (dbeta - (e0 - self.st[0])) * np.exp(-self.r * t), 0.0)
        held = self._held
        held[0], held[1], held[2], held[3] = e0, vv, dz, cp
        self.dz = dz
        M = self.shape[0] * self.shape[1]
        step_kernel(self._c2, self._cen2, self._w22, self.st.reshape(7, M), held.reshape(4, M),
                    self._out.reshape(len(OUT_ROWS), M))
        return self._out


def _rows3(a, b, c, runs: int) -> np.ndarray:
    out = np.empty((3, runs))
    out[0], out[1], out[2] = a, b, c
    return out


class Channel:
    """One backstepping channel (second-order, inertia ``J``); see the module docstring.

    ``kind`` is ``pos``, ``z`` (gravity) or ``att`` (gyroscopic terms, two extra estimates).
    A one-element :class:`_Bank`: the same compiled arithmetic the loops use.
    """

    _STATE = ("y1", "y2", "th1", "th2", "th3", "th2y", "th2z")

    def __init__(self, cfg: RBFADFOBCConfig, inertia: float, kind: str, dt: float, g: float = 9.8,
                 fractional: bool = True):
        self.cfg, self.J, self.kind, self.dt, self.g = cfg, float(inertia), kind, float(dt), g
        self.fractional = fractional and cfg.beta != 0.0
        self.reset()

    def reset(self, theta_y: float = 0.0, theta_z: float = 0.0) -> None:
        """Back to the initial estimates; ``theta_y``, ``theta_z`` seed the gyroscopic ones."""
        self._bank = _Bank([[self.cfg]], (self.J,), (self.kind,), self.dt, self.g, self.fractional,
                           ((theta_y, theta_z),))
        self.z1_0 = None
        self.last: Dict[str, float] = {}

    def __getattr__(self, name):
        if name in Channel._STATE:
            return float(self.__dict__["_bank"].st[Channel._STATE.index(name), 0, 0])
        raise AttributeError(name)

    def fractional_input(self, p: float, pd: float) -> float:
        """Signal fed to D^beta this step (Caputo: z1 - z1(0))."""
        z1 = (p - pd) - self.y1
        if self.z1_0 is None:
            self.z1_0 = z1
        return z1 - self.z1_0 if self.cfg.fo_start == "caputo" else z1

    def step(self, t: float, p: float, v: float, pd: float, vd: float, dbeta: float, coupling: float = 0.0):
        """Control output u for this step, then advance the internal states over ``dt``.

        ``dbeta`` is D^beta of :meth:`fractional_input` (ignored when not fractional).
        """
        pre = self._bank.st[:, 0, 0].tolist()
        out = self._bank.step(t, np.full((1, 1), p - pd), np.full((1, 1), v - vd), np.full((1, 1), dbeta),
                              np.full((1, 1), coupling))
        self.last = _last(out[:, 0, 0].tolist(), float(self._bank.dz[0, 0]), pre, self.kind == "att")
        return float(out[0, 0, 0])


#: Signals of one channel in ``internals()`` (``<channel>.<signal>``); attitude channels add
#: :data:`ATT_CHANNEL_SIGNALS`.
CHANNEL_SIGNALS = ("z1", "z2", "alpha", "E", "Q", "y1", "y2", "theta1", "theta2", "theta3")
ATT_CHANNEL_SIGNALS = ("theta2y", "theta2z")


def _last(o, dz, pre, att: bool) -> Dict[str, float]:
    d = {"z1": o[1], "z2": o[2], "alpha": o[3], "E": dz, "Q": o[4], "y1": pre[0], "y2": pre[1],
         "theta1": pre[2], "theta2": pre[3], "theta3": pre[4]}
    if att:
        d.update(theta2y=pre[5], theta2z=pre[6])
    return d


class RBFBatchLoop:
    """Three channels of ``len(cfgs)`` runs sharing one Oustaloup operator; run ``r`` uses ``cfgs[r]``.

    The single-run loops are this class with one run, so element ``[channel, run]`` of
    a batch equals that run alone, bit for bit.
    """

    def __init__(self, cfgs: Sequence[RBFADFOBCConfig], inertias: Sequence[float], kinds: Sequence[str],
                 dt: float, g: float, fractional: bool, names: Sequence[str], extra=((0.0, 0.0),) * 3):
        self.runs = len(cfgs)
        per = [[c.for_channel(n) for c in cfgs] for n in names]        # [channel][run]
        self.bank = _Bank(per, inertias, kinds, dt, g, fractional, extra)
        self.kinds = tuple(kinds)
        self.op = None
        if self.bank.frac.any():
            fo = {(c.fo_n, c.fo_wb, c.fo_wh) for c in per[0]}
            if len(fo) != 1:
                raise BatchError("rbf_adfobc Oustaloup settings (fo_n, fo_wb, fo_wh) differ between runs")
            n, wb, wh = fo.pop()
            betas = np.where(self.bank.frac, self.bank.beta, 0.0)
            self.op = Oustaloup(betas, dt, channels=3, n=n, wb=wb, wh=wh, batch=self.runs)
        self.reset()

    def reset(self) -> None:
        """Back to the initial estimates and an Oustaloup filter at rest."""
        self.bank.reset()
        self.z1_0 = None
        self._pre = None
        if self.op is not None:
            self.op.reset()

    def step(self, t: float, ps, vs, pds, vds, couplings=0.0, keep: bool = False) -> np.ndarray:
        """Outputs (3, runs) for this step; every state advances one period."""
        e0, vv = ps - pds, vs - vds
        d = 0.0
        if self.op is not None:
            z1 = e0 - self.bank.st[0]
            if self.z1_0 is None:
                self.z1_0 = z1
            d = self.op.step(np.where(self.bank.caputo, z1 - self.z1_0, z1))
        if keep:
            self._pre = self.bank.st.copy()
        return self.bank.step(t, e0, vv, d, couplings)[0]

    def internals(self, names: Sequence[str], run: int = 0) -> Dict[str, float]:
        """The last step's signals of one run, ``{"x.z1": ..., ...}``."""
        out: Dict[str, float] = {}
        if self._pre is None:
            return out
        o = self.bank._out
        for ci, n in enumerate(names):
            d = _last(o[:, ci, run].tolist(), float(self.bank.dz[ci, run]), self._pre[:, ci, run].tolist(),
                      self.kinds[ci] == "att")
            for k, v in d.items():
                out[f"{n}.{k}"] = float(v)
        return out


class RBFPositionBatch:
    """RBF-ADFOBC position loop of many runs: ``virtual`` returns (ux, uy, uz) arrays."""

    def __init__(self, cfgs: Sequence[RBFADFOBCConfig], params, dt: float, keep: bool = False):
        tl = {c.tilt_limit for c in cfgs}
        if len(tl) != 1:
            raise BatchError("rbf_adfobc tilt_limit differs between runs")
        self.tilt_limit = tl.pop()
        self.runs = len(cfgs)
        self.keep = keep
        self.loop = RBFBatchLoop(cfgs, (params.m,) * 3, ("pos", "pos", "z"), dt, params.g, True, ("x", "y", "z"))

    def reset(self) -> None:
        """Back to the initial estimates."""
        self.loop.reset()

    def virtual(self, t: float, x, ref):
        """Virtual controls (ux, uy, uz) [N] of every run, tilt-limited, as arrays."""
        u = self.loop.step(t, _rows3(x[0], x[2], x[4], self.runs), _rows3(x[1], x[3], x[5], self.runs),
                           np.array(ref.pos, dtype=float)[:, None], np.array(ref.vel, dtype=float)[:, None],
                           keep=self.keep)
        ux, uy, uz = u[0], u[1], u[2]
        lim = self.tilt_limit
        if lim < math.pi / 2:
            with np.errstate(all="ignore"):
                cap = math.tan(lim) * uz
                mag = np.hypot(ux, uy)
                m = (uz > 0) & (mag > cap)
                ux, uy = np.where(m, ux * cap / mag, ux), np.where(m, uy * cap / mag, uy)
        return ux, uy, uz


class RBFAttitudeBatch:
    """RBF-ADFOBC attitude loop of many runs: ``step`` returns (u2, u3, u4) arrays."""

    def __init__(self, cfgs: Sequence[RBFADFOBCConfig], params, dt: float, keep: bool = False):
        p = params
        sr = {(c.setpoint_rate, c.setpoint_bandwidth) for c in cfgs}
        fa = {bool(c.fractional_attitude) for c in cfgs}
        if len(sr) != 1 or len(fa) != 1:
            raise BatchError("rbf_adfobc setpoint_rate or fractional_attitude differs between runs")
        self.runs = len(cfgs)
        self.keep = keep
        self.loop = RBFBatchLoop(cfgs, (p.Ix, p.Iy, p.Iz), ("att",) * 3, dt, p.g, fa.pop(),
                                 ("roll", "pitch", "yaw"), ((p.Iy, p.Iz), (p.Iz, p.Ix), (p.Ix, p.Iy)))
        mode, bw = sr.pop()
        self._rate = SetpointRate(float(dt), mode, bw)

    def reset(self) -> None:
        """Back to the initial estimates; forget the previous setpoint."""
        self.loop.reset()
        self._rate.reset()

    def step(self, t: float, x, sp):
        """Torques (u2, u3, u4) [N m] of every run, as arrays."""
        rd = self._rate(sp)
        n = self.runs
        u = self.loop.step(t, _rows3(x[6], x[8], x[10], n), _rows3(x[7], x[9], x[11], n),
                           _rows3(sp[0], sp[1], sp[2], n), _rows3(rd[0], rd[1], rd[2], n),
                           _rows3(x[9] * x[11], x[7] * x[11], x[7] * x[9], n), keep=self.keep)
        return u[0], u[1], u[2]
