r"""RBF-ADFOBC: adaptive fractional-order backstepping with RBF networks (Sections 3-4).

Each of the six channels (x, y, z in the position loop; roll, pitch, yaw in the attitude
loop) runs the same recursion, written for the x channel (Eqs. 13-39) with state
``(p, v)``, reference ``(p_d, v_d)`` and the channel's inertia ``J`` (m, Ix, Iy, Iz):

.. math::

    \dot y_1 &= -\frac{\hat\tau}{2J} y_2 - \frac{\lambda\hat\tau}{2} y_1, \qquad
    \dot y_2 = -\frac{2}{\hat\tau} y_2 + \frac{4}{\hat\tau} u_c                 && \text{(Eq. 20)}\\
    z_1 &= p - p_d - y_1, \qquad E = (D^\beta z_1 - z_1)\, e^{-r t}              && \text{(Eq. 21)}\\
    \alpha &= -(c_1 + \tfrac32) z_1 - \frac{b_1 z_1}{2 a_1}\hat\theta_1 S_1^\top S_1 - h E
                                                                                  && \text{(Eq. 27)}\\
    z_2 &= v - \alpha - \dot p_d + \frac{\hat\tau}{2J} y_2                       \\
    Q &= -(c_2 + \tfrac32) z_2 - \frac{b_2 z_2}{2 a_2}\hat\theta_3 S_2^\top S_2
         + h z_1 \rho(z_2, \varepsilon) E, \qquad u = \hat\theta_2 Q              && \text{(Eq. 35)}\\
    \dot{\hat\theta}_1 &= \gamma_1 \frac{b_1 z_1^2}{2 a_1} S_1^\top S_1 - \nu_1\hat\theta_1,\quad
    \dot{\hat\theta}_2 = -\gamma_2 z_2 Q - \nu_2\hat\theta_2,\quad
    \dot{\hat\theta}_3 = \gamma_3 \frac{b_2 z_2^2}{2 a_2} S_2^\top S_2 - \nu_3\hat\theta_3

with :math:`S_1 = S(y_1)`, :math:`S_2 = S(\alpha)` and
:math:`\rho(z, \varepsilon) = 1/z` for :math:`|z| > \varepsilon`, else :math:`1/\varepsilon`.
The z channel adds gravity, :math:`u_z = \hat\theta_2 (Q + g)`; the attitude channels add the
gyroscopic terms with two more estimates (Eqs. 40-57), e.g. roll
:math:`u_2 = \hat\theta_{2x} Q - (\hat\theta_{2y} - \hat\theta_{2z})\dot\theta\dot\psi`.
The position loop's ``(ux, uy, uz)`` go through the Eq. 15 inversion shared with the baselines.

Two variants (``variant``):

* ``paper`` -- the law as written: the coordinate change uses the estimate
  :math:`\hat J = \hat\theta_2`, the compensator is driven by the whole virtual control
  (gravity included), the :math:`\rho` cross-term is on, the fractional term acts in all
  six channels, no bounds on the estimates.
* ``stable`` (default) -- our documented deviations, each its own parameter
  (``nominal_coords``, ``gravity_free_compensator``, ``rho_term``, ``fractional_attitude``,
  ``compensator``, ``estimate_bounds``); see ``docs/rbf_adfobc_reproduction.md``.

Integration: the fractional operator is the discrete Oustaloup filter at the control
period; the compensator and adaptive states are integrated with ``substeps`` explicit
Euler substeps per control period, holding the measurement (the stiff-safe choice we made;
at 1 kHz the default is 10 substeps, i.e. 0.1 ms).  The controller never reads the plant's
true delay or mass: ``tau_hat`` is its own delay estimate and ``J`` its nominal model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np

from .cascade import CascadePosition, SetpointRate
from .config_util import ConfigError, check_finite, check_positive, from_mapping
from .contract import AttitudeSetpoint, ControllerSpec, register
from .fractional import Oustaloup
from .rbf import RBFNet
from .rbf_kernel import C_ROWS, OUT_ROWS, step_kernel, warm_up

__all__ = ["RBFADFOBCConfig", "RBFPosition", "RBFAttitude", "Channel", "RBFBatchLoop", "RBFPositionBatch",
           "RBFAttitudeBatch", "BatchError"]


@dataclass(frozen=True)
class RBFADFOBCConfig:
    """Parameters of RBF-ADFOBC (Table 2 defaults, the same in every channel).

    Attributes
    ----------
    a1, a2, b1, b2, c1, c2 : float
        Table 2's a, b (networks 1 and 2) and c·1, c·2.
    gamma1, gamma2, gamma3, nu1, nu2, nu3 : float
        Adaptation gains and sigma-modification rates of the three estimates.
    h, r, lam, eps : float
        Fractional-term gain, its decay rate [1/s], compensator gain, rho threshold.
    beta : float
        Fractional order, in (-1, 1).
    variant : str
        ``paper`` or ``stable`` (sets the defaults of the switches below when they are None).
    tau_hat : float
        The controller's own delay estimate [s] (> 0; never the plant's true delay).
    fo_n, fo_wb, fo_wh : Oustaloup order and band [rad/s].
    fo_start : str
        ``caputo`` (feed z1 - z1(0)), ``rl`` (feed z1) or ``auto`` (caputo in both variants;
        rl orders beta like the paper but loses the (2, 0.10) cell, see the report).
    rbf_lo, rbf_hi, rbf_nodes, rbf_width : centers evenly on [lo, hi], common width.
    substeps : int
        Euler substeps of the compensator and adaptive states per control period.
    nominal_coords : bool or "auto"
        Use the nominal J (not the estimate) in the coordinate change tau/(2J).
    gravity_free_compensator : bool or "auto"
        Drive the z compensator with the gravity-free part of uz.
    rho_term : bool or "auto"
        Include the h z1 rho(z2, eps) E cross-term of Q.
    fractional_attitude : bool or "auto"
        Apply the fractional term in the attitude channels too.
    compensator : bool or "auto"
        Run the Pade compensation system (off: y1 = y2 = 0).
    estimate_bounds : [lo, hi], "none" or "auto"
        Projection of the inertia estimates onto [lo, hi] x nominal ("none": unbounded).
    theta1_init, theta3_init : float
        Initial network-weight estimates (>= 0; default 0).
    theta2_init_scale : float
        Initial inertia estimate as a multiple of the nominal m or I (> 0; default 1).
    y1_leak : float or "auto"
        Extra leak [1/s] of the compensator state y1 (``- y1_leak * y1`` in its equation);
        0 is the paper's.  Without it y1 integrates the steady control and becomes a
        steady tracking offset (about 1 m on the helix).
    tilt_limit : float or "auto"
        Limit [rad] of the tilt the position loop asks for: the horizontal virtual
        control is scaled to at most ``tan(tilt_limit) * uz`` (pi/2: no limit).
        "auto" (every switch's default) takes the value of ``variant``.
    gravity_ff : bool
        The z channel's u = theta2 (Q + g).
    setpoint_rate, setpoint_bandwidth : attitude-setpoint rate estimate (see cascade).
    per_channel : dict or None
        Overrides per channel, e.g. ``{"z": {"c1": 3.0}, "roll": {"beta": 0.1}}``; keys
        ``x, y, z, roll, pitch, yaw``, values any of the fields above (Table 2 per channel).
    """

    CHANNELS = ("x", "y", "z", "roll", "pitch", "yaw")

    a1: float = 5.0
    a2: float = 5.0
    b1: float = 1.0
    b2: float = 1.0
    c1: float = 5.0
    c2: float = 5.0
    gamma1: float = 10.0
    gamma2: float = 10.0
    gamma3: float = 10.0
    nu1: float = 10.0
    nu2: float = 10.0
    nu3: float = 10.0
    h: float = 2.0
    r: float = 0.1
    lam: float = 2.0
    eps: float = 0.01
    beta: float = 0.5
    variant: str = "stable"
    tau_hat: float = 0.05
    fo_n: int = 5
    fo_wb: float = 1e-3
    fo_wh: float = 1e3
    fo_start: str = "auto"
    rbf_lo: float = -2.0
    rbf_hi: float = 2.0
    rbf_nodes: int = 5
    rbf_width: float = 2.0
    substeps: int = 10
    nominal_coords: object = "auto"
    gravity_free_compensator: object = "auto"
    rho_term: object = "auto"
    fractional_attitude: object = "auto"
    compensator: object = "auto"
    estimate_bounds: object = "auto"
    theta1_init: float = 0.0
    theta3_init: float = 0.0
    theta2_init_scale: float = 1.0
    y1_leak: object = "auto"
    tilt_limit: object = "auto"
    gravity_ff: bool = True
    setpoint_rate: str = "filtered"
    setpoint_bandwidth: float = 50.0
    per_channel: object = None

    _STABLE = {"nominal_coords": True, "gravity_free_compensator": True, "rho_term": False,
               "fractional_attitude": False, "compensator": True, "estimate_bounds": (0.5, 2.0),
               "y1_leak": 20.0, "tilt_limit": 1.0, "fo_start": "caputo"}
    _PAPER = {"nominal_coords": False, "gravity_free_compensator": False, "rho_term": True,
              "fractional_attitude": True, "compensator": True, "estimate_bounds": None,
              "y1_leak": 0.0, "tilt_limit": math.pi / 2, "fo_start": "caputo"}
    _NUMERIC = ("y1_leak", "tilt_limit")

    def __post_init__(self) -> None:
        o = "rbf_adfobc"
        for name in ("a1", "a2", "b1", "b2", "c1", "c2", "gamma1", "gamma2", "gamma3", "lam", "eps",
                     "tau_hat", "fo_wb", "fo_wh", "rbf_width", "setpoint_bandwidth"):
            check_positive(o, name, getattr(self, name))
        check_positive(o, "theta2_init_scale", self.theta2_init_scale)
        for name in ("nu1", "nu2", "nu3", "h", "r", "theta1_init", "theta3_init"):
            check_positive(o, name, getattr(self, name), allow_zero=True)
        b = check_finite(o, "beta", self.beta)
        if not -1.0 < b < 1.0:
            raise ConfigError(f"{o}.beta must lie in (-1, 1), got {self.beta!r}")
        if self.variant not in ("paper", "stable"):
            raise ConfigError(f"{o}.variant must be 'paper' or 'stable', got {self.variant!r}")
        if self.fo_start not in ("caputo", "rl", "auto"):
            raise ConfigError(f"{o}.fo_start must be 'caputo', 'rl' or 'auto', got {self.fo_start!r}")
        for name in ("fo_n", "rbf_nodes", "substeps"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{o}.{name} must be an integer >= 1, got {v!r}")
        if self.fo_wb >= self.fo_wh:
            raise ConfigError(f"{o}.fo_wb must be below fo_wh, got {self.fo_wb!r} >= {self.fo_wh!r}")
        if self.setpoint_rate not in SetpointRate.MODES:
            raise ConfigError(f"{o}.setpoint_rate must be one of {SetpointRate.MODES}, got {self.setpoint_rate!r}")
        defaults = self._STABLE if self.variant == "stable" else self._PAPER
        for name, default in defaults.items():
            v = getattr(self, name)
            if isinstance(v, str) and v in ("auto", "none"):
                # ROS parameters cannot be null: "auto" = the variant's default, "none" = off.
                v = None if v == "auto" else ("none" if name == "estimate_bounds" else v)
                object.__setattr__(self, name, v)
            if v is None or (name == "estimate_bounds" and v == "none"):
                object.__setattr__(self, name, default if v is None else None)
            elif name == "fo_start":
                pass
            elif name in self._NUMERIC:
                check_positive(o, name, v, allow_zero=name == "y1_leak")
                object.__setattr__(self, name, float(v))
            elif name != "estimate_bounds" and not isinstance(v, bool):
                raise ConfigError(f"{o}.{name} must be true, false or null, got {v!r}")
        eb = self.estimate_bounds
        if isinstance(eb, str):
            try:
                eb = tuple(float(v) for v in eb.split(","))
            except ValueError:
                raise ConfigError(f"{o}.estimate_bounds must be 'lo,hi', 'none' or 'auto', got {eb!r}") from None
        if eb is not None:
            if len(tuple(eb)) != 2 or not (0 < float(eb[0]) < float(eb[1])):
                raise ConfigError(f"{o}.estimate_bounds must be [lo, hi] with 0 < lo < hi, got {eb!r}")
            object.__setattr__(self, "estimate_bounds", (float(eb[0]), float(eb[1])))

        pc = self.per_channel
        if pc is not None:
            if not isinstance(pc, dict) or any(k not in self.CHANNELS for k in pc):
                raise ConfigError(f"{o}.per_channel must map channel names {self.CHANNELS} to overrides, "
                                  f"got {pc!r}")
            for k, v in pc.items():
                if not isinstance(v, dict) or "per_channel" in v or "variant" in v:
                    raise ConfigError(f"{o}.per_channel.{k} must be a mapping of fields (not variant), got {v!r}")
                self.for_channel(k)  # validates

    @classmethod
    def from_dict(cls, data) -> "RBFADFOBCConfig":
        """Build from a mapping, rejecting unknown keys."""
        return from_mapping(cls, data)

    def for_channel(self, name: str) -> "RBFADFOBCConfig":
        """The config of one channel (this one with that channel's overrides)."""
        from dataclasses import replace

        over = (self.per_channel or {}).get(name)
        if not over:
            return self
        try:
            return replace(self, per_channel=None, **over)
        except TypeError as exc:
            raise ConfigError(f"rbf_adfobc.per_channel.{name}: {exc}") from None


def _consts(cfg: RBFADFOBCConfig, inertia: float, kind: str, g: float, dt: float, theta_yz=(0.0, 0.0)) -> dict:
    """The kernel's constants (:data:`~fo_quad_control.rbf_kernel.C_ROWS`) of one channel."""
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


class BatchError(ValueError):
    """The runs asked for cannot share one batch (a setting differs between them)."""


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

    def __init__(self, cfgs: Sequence[RBFADFOBCConfig], params, dt: float, keep: bool = False):  # noqa: D107
        tl = {c.tilt_limit for c in cfgs}
        if len(tl) != 1:
            raise BatchError("rbf_adfobc tilt_limit differs between runs")
        self.tilt_limit = tl.pop()
        self.runs = len(cfgs)
        self.keep = keep
        self.loop = RBFBatchLoop(cfgs, (params.m,) * 3, ("pos", "pos", "z"), dt, params.g, True, ("x", "y", "z"))

    def reset(self) -> None:
        self.loop.reset()

    def virtual(self, t: float, x, ref):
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

    def __init__(self, cfgs: Sequence[RBFADFOBCConfig], params, dt: float, keep: bool = False):  # noqa: D107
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
        self.loop.reset()
        self._rate.reset()

    def step(self, t: float, x, sp):
        rd = self._rate(sp)
        n = self.runs
        u = self.loop.step(t, _rows3(x[6], x[8], x[10], n), _rows3(x[7], x[9], x[11], n),
                           _rows3(sp[0], sp[1], sp[2], n), _rows3(rd[0], rd[1], rd[2], n),
                           _rows3(x[9] * x[11], x[7] * x[11], x[7] * x[9], n), keep=self.keep)
        return u[0], u[1], u[2]


class RBFPosition(CascadePosition):
    """RBF-ADFOBC position loop (x, y, z) followed by the Eq. 15 inversion (one run)."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float, inversion):  # noqa: D107
        super().__init__(params, dt, inversion)
        self.cfg = cfg
        self._b = RBFPositionBatch([cfg], params, self.dt, keep=True)
        self.loop = self._b.loop

    def _reset(self) -> None:
        self._b.reset()

    def virtual(self, t: float, x: Sequence[float], ref) -> Tuple[float, float, float]:
        """Virtual controls (ux, uy, uz) [N]."""
        ux, uy, uz = self._b.virtual(t, x, ref)
        return float(ux[0]), float(uy[0]), float(uz[0])

    def internals(self) -> Dict[str, float]:
        out = super().internals()
        out.update(self.loop.internals(("x", "y", "z")))
        return out


class RBFAttitude:
    """RBF-ADFOBC attitude loop (roll, pitch, yaw) with the gyroscopic estimates (one run)."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float):  # noqa: D107
        self.cfg, self.params, self.dt = cfg, params, float(dt)
        self._b = RBFAttitudeBatch([cfg], params, self.dt, keep=True)
        self.loop = self._b.loop

    def reset(self) -> None:
        """Back to the initial estimates; forget the previous setpoint."""
        self._b.reset()

    def step(self, t: float, x: Sequence[float], sp: AttitudeSetpoint) -> Tuple[float, float, float]:
        """Torques (u2, u3, u4) [N m]."""
        u = self._b.step(t, x, sp)
        return float(u[0][0]), float(u[1][0]), float(u[2][0])

    def internals(self) -> Dict[str, float]:
        """z1, z2, alpha, E, estimates and compensator states per channel."""
        return self.loop.internals(("roll", "pitch", "yaw"))


register(ControllerSpec("rbf_adfobc", RBFADFOBCConfig, RBFPosition, RBFAttitude,
                        "RBF-ADFOBC, adaptive fractional-order backstepping (Sections 3-4)"))
