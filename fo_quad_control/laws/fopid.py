r"""Fractional-order PID, one per channel in both loops (Section 6).

.. math::

    C(s) = K_p + K_i s^{-\lambda} + K_d s^{\mu}

with the paper's PSO gains :math:`K_p = 4.0124, K_i = 3.3088, K_d = 2.9811,
\lambda = 0.6861, \mu = 1.1786`.  The error is :math:`e = x_d - x` and the
derivative acts on the full error, setpoint included.  :math:`s^\mu` for
:math:`1 < \mu < 2` is realized as :math:`s^{\mu - 1}` applied to :math:`\dot e`
(the reference and measured rates in the position loop; in the attitude loop the
measured rate and the backward difference of the setpoint).  :math:`s^{-\lambda}`
follows the floor rule of :mod:`fo_quad_control.ops.fractional`.  Both operators are
Oustaloup filters discretized at the control period.  The z channel adds ``m g``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np

from fo_quad_control.config import ConfigError, from_mapping
from fo_quad_control.contract import CASCADE_DIAGNOSTICS, AttitudeSetpoint, ControllerSpec, register
from fo_quad_control.laws.cascade import CascadePosition, SetpointRate
from fo_quad_control.ops.fractional import Oustaloup
from fo_quad_msgs.params import check_fields, param

__all__ = ["FOPIDConfig", "FOPIDPosition", "FOPIDAttitude", "PER_RUN"]


@dataclass(frozen=True)
class FOPIDConfig:
    """Gains and operator settings of the FOPID (the same in every channel).

    Attributes
    ----------
    kp, ki, kd : float
        Proportional, fractional-integral and fractional-derivative gains (> 0).
    lam : float
        Integral order lambda, in (0, 2).
    mu : float
        Derivative order mu, in (0, 2).
    n, wb, wh : Oustaloup order and band [rad/s].
    gravity_ff : bool
        Add ``m g`` to the z virtual control.
    setpoint_rate, setpoint_bandwidth : str, float
        How the attitude loop estimates the setpoint rate (see
        :class:`~fo_quad_control.laws.cascade.SetpointRate`); default a 10 rad/s filtered
        difference, the convention that brings Table 19's FOPID column within 3.5 %.
    """

    kp: float = param(4.0124, lo=0.0, doc="proportional gain Kp")
    ki: float = param(3.3088, lo=0.0, doc="fractional-integral gain Ki")
    kd: float = param(2.9811, lo=0.0, doc="fractional-derivative gain Kd")
    lam: float = param(0.6861, lo=0.0, hi=2.0, lo_open=True, hi_open=True, doc="integral order lambda")
    mu: float = param(1.1786, lo=0.0, hi=2.0, lo_open=True, hi_open=True, doc="derivative order mu")
    n: int = param(5, lo=1, integer=True, doc="Oustaloup order N (2N+1 pole/zero pairs)")
    wb: float = param(1e-3, lo=0.0, lo_open=True, unit="rad/s", doc="Oustaloup band, low edge")
    wh: float = param(1e3, lo=0.0, lo_open=True, unit="rad/s", doc="Oustaloup band, high edge")
    gravity_ff: bool = param(True, doc="add m g to the z virtual control")
    setpoint_rate: str = param("filtered", choices=SetpointRate.MODES, doc="attitude-setpoint rate estimate")
    setpoint_bandwidth: float = param(10.0, lo=0.0, lo_open=True, unit="rad/s",
                                      doc="bandwidth of the filtered setpoint rate")

    def __post_init__(self) -> None:
        check_fields(self, "fopid", skip=("gravity_ff",))
        if self.wb >= self.wh:
            raise ConfigError(f"fopid.wb must be below fopid.wh, got wb={self.wb!r}, wh={self.wh!r}")

    @classmethod
    def from_dict(cls, data) -> "FOPIDConfig":
        """Build from a mapping, rejecting unknown keys."""
        return from_mapping(cls, data)


#: The fields that may differ between the runs of one batch (one value per run); the others
#: (Oustaloup order and band, feed-forward, setpoint rate) are shared.
PER_RUN = ("kp", "ki", "kd", "lam", "mu")


class _FOPIDChannels:
    """Three FOPID channels sharing vectorized Oustaloup operators.

    With ``batch`` they filter that many runs at once (inputs of shape ``(3, batch)``); with
    ``cfgs`` (one config per run) each run has its own gains and orders (:data:`PER_RUN`).
    """

    def __init__(self, cfg: FOPIDConfig, dt: float, batch=None, cfgs=None):
        self.cfg = cfg
        kw = dict(channels=3, n=cfg.n, wb=cfg.wb, wh=cfg.wh, batch=batch)
        if cfgs is None:
            lam, mu = cfg.lam, cfg.mu
            self.kp, self.ki, self.kd = cfg.kp, cfg.ki, cfg.kd
        else:
            lam, mu = (np.array([getattr(c, k) for c in cfgs]) for k in ("lam", "mu"))
            self.kp, self.ki, self.kd = (np.array([getattr(c, k) for c in cfgs]) for k in ("kp", "ki", "kd"))
        # Integral s^-lam: orders in (-1, 0) use the floor rule directly; lam in [1, 2)
        # integrates once more by hand.
        extra = np.asarray(lam) >= 1.0
        int_order = np.where(extra, -(np.asarray(lam) - 1.0), -np.asarray(lam))
        der_order = np.asarray(mu) - 1.0
        if cfgs is None:
            self._extra_int = bool(extra)
            self.integ = None if int_order == 0 else Oustaloup(float(int_order), dt, **kw)
            self.deriv = None if der_order == 0 else Oustaloup(float(der_order), dt, **kw)
        else:   # per run; an order of 0 passes its input through unchanged, as the single run does
            self._extra_int = extra if extra.any() else False
            self.integ = None if not int_order.any() else Oustaloup(np.tile(int_order, (3, 1)), dt, **kw)
            self.deriv = None if not der_order.any() else Oustaloup(np.tile(der_order, (3, 1)), dt, **kw)
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        for op in (self.integ, self.deriv):
            if op is not None:
                op.reset()
        self._acc = 0.0
        self.last_i = self.last_d = 0.0

    def __call__(self, e: Sequence[float], edot: Sequence[float]) -> np.ndarray:
        e = np.asarray(e, dtype=float)
        ed = np.asarray(edot, dtype=float)
        src = e
        if self._extra_int is True:
            self._acc = self._acc + self.dt * e
            src = self._acc
        elif self._extra_int is not False:   # some runs of a batch integrate once more
            self._acc = self._acc + self.dt * e
            src = np.where(self._extra_int, self._acc, e)
        i_term = src if self.integ is None else self.integ.step(src)
        d_term = ed if self.deriv is None else self.deriv.step(ed)
        self.last_i, self.last_d = i_term, d_term
        return self.kp * e + self.ki * i_term + self.kd * d_term


def _rows(u: np.ndarray):
    """Three floats of a single run, or three arrays of a batch."""
    return u.tolist() if u.ndim == 1 else (u[0], u[1], u[2])


class FOPIDPosition(CascadePosition):
    """FOPID position loop on x, y, z with ``m g`` feed-forward on z."""

    def __init__(self, cfg: FOPIDConfig, params, dt: float, inversion, batch=None, cfgs=None):
        super().__init__(params, dt, inversion)
        self.cfg = cfg
        self._ch = _FOPIDChannels(cfg, self.dt, batch, cfgs)

    def _reset(self) -> None:
        self._ch.reset()

    def virtual(self, t: float, x: Sequence[float], ref) -> Tuple[float, float, float]:
        """Virtual controls (ux, uy, uz) [N]."""
        p, v = ref.pos, ref.vel
        e = (p[0] - x[0], p[1] - x[2], p[2] - x[4])
        ed = (v[0] - x[1], v[1] - x[3], v[2] - x[5])
        ux, uy, uz = _rows(self._ch(e, ed))
        return ux, uy, uz + (self.params.m * self.params.g if self.cfg.gravity_ff else 0.0)


class FOPIDAttitude:
    """FOPID attitude loop on roll, pitch and yaw."""

    def __init__(self, cfg: FOPIDConfig, params, dt: float, batch=None, cfgs=None):
        self.cfg, self.params, self.dt = cfg, params, float(dt)
        self._ch = _FOPIDChannels(cfg, self.dt, batch, cfgs)
        self._rate = SetpointRate(self.dt, cfg.setpoint_rate, cfg.setpoint_bandwidth)
        self._last: Dict[str, float] = {}

    def reset(self) -> None:
        """Return the operators to rest and forget the previous setpoint."""
        self._ch.reset()
        self._rate.reset()

    def step(self, t: float, x: Sequence[float], sp: AttitudeSetpoint) -> Tuple[float, float, float]:
        """Torques (u2, u3, u4) [N m]."""
        rd = self._rate(sp)
        e = (sp[0] - x[6], sp[1] - x[8], sp[2] - x[10])
        ed = (rd[0] - x[7], rd[1] - x[9], rd[2] - x[11])
        u = _rows(self._ch(e, ed))
        self._last = {"e_phi": e[0], "e_theta": e[1], "e_psi": e[2]}
        return u[0], u[1], u[2]

    def internals(self) -> Dict[str, float]:
        """Last attitude errors."""
        return dict(self._last)


register(ControllerSpec("fopid", FOPIDConfig, FOPIDPosition, FOPIDAttitude,
                        "fractional-order PID per channel, PSO gains of Section 6",
                        (CASCADE_DIAGNOSTICS, ("e_phi", "e_theta", "e_psi"))))
