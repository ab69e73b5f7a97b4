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


from .cascade import CascadePosition, SetpointRate
from .config_util import ConfigError, check_finite, check_positive, from_mapping
from .contract import AttitudeSetpoint, ControllerSpec, register
from .fractional import Oustaloup
from .rbf import RBFNet

__all__ = ["RBFADFOBCConfig", "RBFPosition", "RBFAttitude", "Channel"]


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


class Channel:
    """One backstepping channel (second-order, inertia ``J``); see the module docstring.

    ``kind`` is ``pos``, ``z`` (gravity) or ``att`` (gyroscopic terms, two extra estimates).
    """

    def __init__(self, cfg: RBFADFOBCConfig, inertia: float, kind: str, dt: float, g: float = 9.8,
                 fractional: bool = True):
        self.cfg, self.J, self.kind, self.dt, self.g = cfg, float(inertia), kind, float(dt), g
        self.fractional = fractional and cfg.beta != 0.0
        self.net = RBFNet.evenly(cfg.rbf_nodes, cfg.rbf_lo, cfg.rbf_hi, cfg.rbf_width)
        self.reset()

    def reset(self, theta_y: float = 0.0, theta_z: float = 0.0) -> None:
        self.y1 = self.y2 = 0.0
        self.th1 = self.cfg.theta1_init
        self.th2 = self.J * self.cfg.theta2_init_scale
        self.th3 = self.cfg.theta3_init
        self.th2y, self.th2z = theta_y, theta_z
        self._nom_yz = (abs(theta_y), abs(theta_z))
        self.z1_0 = None
        self.last: Dict[str, float] = {}

    # ------------------------------------------------------------------
    def _coords_j(self) -> float:
        return self.J if self.cfg.nominal_coords else self.th2

    def _algebra(self, t: float, p: float, v: float, pd: float, vd: float, dz: float, coupling: float):
        """z1, alpha, z2, Q, u and the network activations for the current internal state.

        ``dz`` is the fractional term E (held over the control step).
        """
        c = self.cfg
        z1 = p - pd - self.y1
        s1 = self.net.sts(self.y1)
        alpha = -(c.c1 + 1.5) * z1 - (c.b1 * z1 / (2 * c.a1)) * self.th1 * s1 - c.h * dz
        jc = self._coords_j()
        z2 = v - alpha - vd + (c.tau_hat / (2 * jc)) * self.y2 if c.compensator else v - alpha - vd
        s2 = self.net.sts(alpha)
        q = -(c.c2 + 1.5) * z2 - (c.b2 * z2 / (2 * c.a2)) * self.th3 * s2
        if c.rho_term and dz != 0.0:
            rho = 1.0 / z2 if abs(z2) > c.eps else 1.0 / c.eps
            q += c.h * z1 * rho * dz
        if self.kind == "z" and c.gravity_ff:
            u = self.th2 * (q + self.g)
            u_comp = self.th2 * q if c.gravity_free_compensator else u
        elif self.kind == "att":
            u = self.th2 * q - (self.th2y - self.th2z) * coupling
            u_comp = u
        else:
            u = self.th2 * q
            u_comp = u
        return z1, s1, alpha, z2, s2, q, u, u_comp

    def fractional_input(self, p: float, pd: float) -> float:
        """Signal fed to D^beta this step (Caputo: z1 - z1(0))."""
        z1 = p - pd - self.y1
        if self.z1_0 is None:
            self.z1_0 = z1
        return z1 - self.z1_0 if self.cfg.fo_start == "caputo" else z1

    def step(self, t: float, p: float, v: float, pd: float, vd: float, dbeta: float, coupling: float = 0.0):
        """Control output u for this step, then advance the internal states over ``dt``.

        ``dbeta`` is D^beta of :meth:`fractional_input` (ignored when not fractional).
        """
        c = self.cfg
        z1 = p - pd - self.y1
        dz = (dbeta - z1) * math.exp(-c.r * t) if self.fractional else 0.0
        z1, s1, alpha, z2, s2, q, u, u_comp = self._algebra(t, p, v, pd, vd, dz, coupling)
        self.last = {"z1": z1, "z2": z2, "alpha": alpha, "E": dz, "Q": q, "y1": self.y1, "y2": self.y2,
                     "theta1": self.th1, "theta2": self.th2, "theta3": self.th3}
        if self.kind == "att":
            self.last.update(theta2y=self.th2y, theta2z=self.th2z)
        # Advance compensator and estimates, measurement held, in Euler substeps.
        h = self.dt / c.substeps
        bounds = c.estimate_bounds
        for i in range(c.substeps):
            if i:
                z1, s1, alpha, z2, s2, q, _u, u_comp = self._algebra(t + i * h, p, v, pd, vd, dz, coupling)
            d_th1 = c.gamma1 * (c.b1 * z1 * z1 / (2 * c.a1)) * s1 - c.nu1 * self.th1
            d_th2 = -c.gamma2 * z2 * (q + (self.g if self.kind == "z" and c.gravity_ff else 0.0)) \
                - c.nu2 * self.th2
            d_th3 = c.gamma3 * (c.b2 * z2 * z2 / (2 * c.a2)) * s2 - c.nu3 * self.th3
            if c.compensator:
                jc = self._coords_j()
                d_y1 = -(c.tau_hat / (2 * jc)) * self.y2 - (c.lam * c.tau_hat / 2 + c.y1_leak) * self.y1
                d_y2 = -(2 / c.tau_hat) * self.y2 + (4 / c.tau_hat) * u_comp
                self.y1 += h * d_y1
                self.y2 += h * d_y2
            if self.kind == "att":
                self.th2y += h * (c.gamma2 * z2 * coupling - c.nu2 * self.th2y)
                self.th2z += h * (-c.gamma2 * z2 * coupling - c.nu2 * self.th2z)
            self.th1 += h * d_th1
            self.th2 += h * d_th2
            self.th3 += h * d_th3
            if bounds is not None:
                lo, hi = bounds
                self.th2 = min(max(self.th2, lo * self.J), hi * self.J)
                if self.kind == "att":
                    ny, nz = self._nom_yz
                    self.th2y = min(max(self.th2y, lo * ny), hi * ny)
                    self.th2z = min(max(self.th2z, lo * nz), hi * nz)
        return u


class _Loop:
    """Three channels sharing one vectorized Oustaloup operator."""

    def __init__(self, cfg: RBFADFOBCConfig, inertias: Sequence[float], kinds: Sequence[str], dt: float,
                 g: float, fractional: bool, names: Sequence[str]):
        self.cfg = cfg
        cfgs = [cfg.for_channel(n) for n in names]
        self.ch = [Channel(c, j, k, dt, g, fractional) for c, j, k in zip(cfgs, inertias, kinds)]
        betas = [c.beta if ch.fractional else 0.0 for c, ch in zip(cfgs, self.ch)]
        self.fractional = any(b != 0.0 for b in betas)
        c0 = cfgs[0]
        self.op = Oustaloup(betas, dt, channels=3, n=c0.fo_n, wb=c0.fo_wb, wh=c0.fo_wh) \
            if self.fractional else None

    def reset(self, extra=((0.0, 0.0),) * 3) -> None:
        for c, e in zip(self.ch, extra):
            c.reset(*e)
        if self.op is not None:
            self.op.reset()

    def step(self, t, ps, vs, pds, vds, couplings=(0.0, 0.0, 0.0)) -> list:
        if self.op is not None:
            d = self.op.step([c.fractional_input(p, pd) for c, p, pd in zip(self.ch, ps, pds)])
        else:
            d = (0.0, 0.0, 0.0)
        return [c.step(t, p, v, pd, vd, float(di), cp)
                for c, p, v, pd, vd, di, cp in zip(self.ch, ps, vs, pds, vds, d, couplings)]

    def internals(self, names: Sequence[str]) -> Dict[str, float]:
        out = {}
        for n, c in zip(names, self.ch):
            for k, v in c.last.items():
                out[f"{n}.{k}"] = float(v)
        return out


class RBFPosition(CascadePosition):
    """RBF-ADFOBC position loop (x, y, z) followed by the Eq. 15 inversion."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float, inversion):  # noqa: D107
        super().__init__(params, dt, inversion)
        self.cfg = cfg
        self.loop = _Loop(cfg, (params.m,) * 3, ("pos", "pos", "z"), self.dt, params.g, True, ("x", "y", "z"))

    def _reset(self) -> None:
        self.loop.reset()

    def virtual(self, t: float, x: Sequence[float], ref) -> Tuple[float, float, float]:
        """Virtual controls (ux, uy, uz) [N]."""
        ux, uy, uz = self.loop.step(t, (x[0], x[2], x[4]), (x[1], x[3], x[5]), ref.pos, ref.vel)
        lim = self.cfg.tilt_limit
        if lim < math.pi / 2 and uz > 0:
            cap = math.tan(lim) * uz
            mag = math.hypot(ux, uy)
            if mag > cap:
                ux, uy = ux * cap / mag, uy * cap / mag
        return ux, uy, uz

    def internals(self) -> Dict[str, float]:
        out = super().internals()
        out.update(self.loop.internals(("x", "y", "z")))
        return out


class RBFAttitude:
    """RBF-ADFOBC attitude loop (roll, pitch, yaw) with the gyroscopic estimates."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float):  # noqa: D107
        self.cfg, self.params, self.dt = cfg, params, float(dt)
        p = params
        self.loop = _Loop(cfg, (p.Ix, p.Iy, p.Iz), ("att",) * 3, self.dt, p.g, bool(cfg.fractional_attitude),
                          ("roll", "pitch", "yaw"))
        self._extra = ((p.Iy, p.Iz), (p.Iz, p.Ix), (p.Ix, p.Iy))
        self._rate = SetpointRate(self.dt, cfg.setpoint_rate, cfg.setpoint_bandwidth)

    def reset(self) -> None:
        """Back to the initial estimates; forget the previous setpoint."""
        self.loop.reset(self._extra)
        self._rate.reset()

    def step(self, t: float, x: Sequence[float], sp: AttitudeSetpoint) -> Tuple[float, float, float]:
        """Torques (u2, u3, u4) [N m]."""
        rd = self._rate(sp)
        coup = (x[9] * x[11], x[7] * x[11], x[7] * x[9])
        u = self.loop.step(t, (x[6], x[8], x[10]), (x[7], x[9], x[11]), sp, rd, coup)
        return u[0], u[1], u[2]

    def internals(self) -> Dict[str, float]:
        """z1, z2, alpha, E, estimates and compensator states per channel."""
        return self.loop.internals(("roll", "pitch", "yaw"))


register(ControllerSpec("rbf_adfobc", RBFADFOBCConfig, RBFPosition, RBFAttitude,
                        "RBF-ADFOBC, adaptive fractional-order backstepping (Sections 3-4)"))
