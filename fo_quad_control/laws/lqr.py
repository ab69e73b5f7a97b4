r"""LQR with integral action, one loop per channel (Section 6, Table 18).

Each channel has the augmented state :math:`[e, \dot e, \xi]` with
:math:`e = x - x_d` and :math:`\dot\xi = x_d - x = -e`, so

.. math::

    A = \begin{bmatrix}0&1&0\\0&0&0\\-1&0&0\end{bmatrix},\quad
    B = \begin{bmatrix}0\\1/J\\0\end{bmatrix},\quad
    K = R^{-1} B^\top P,\quad u = -K [e, \dot e, \xi]^\top,

where :math:`P` solves the continuous algebraic Riccati equation and :math:`J` is
m (position channels) or :math:`I_x, I_y, I_z` (attitude).  With
:math:`Q = \mathrm{diag}(1000, 20, 100)`, :math:`R = 3` this reproduces Table 18.
The z channel adds the gravity feed-forward :math:`m g`.  The integrators are
advanced by forward Euler at the control period.
"""

from __future__ import annotations

import functools

from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np
from scipy.linalg import solve_continuous_are

from fo_quad_control.config import ConfigError, check_positive, from_mapping
from fo_quad_control.contract import CASCADE_DIAGNOSTICS, AttitudeSetpoint, ControllerSpec, register
from fo_quad_control.laws.cascade import CascadePosition, SetpointRate
from fo_quad_msgs.params import check_fields, param

__all__ = ["LQRConfig", "lqr_gain", "LQRPosition", "LQRAttitude"]


@dataclass(frozen=True)
class LQRConfig:
    """Weights of the per-channel LQR (Table 18).

    Attributes
    ----------
    q : tuple of 3 floats
        Diagonal of Q for ``[e, edot, xi]``.
    r : float
        Input weight R.
    gravity_ff : bool
        Add ``m g`` to the z virtual control.
    setpoint_rate, setpoint_bandwidth : str, float
        How the attitude loop estimates the setpoint rate (see
        :class:`~fo_quad_control.laws.cascade.SetpointRate`); default a 50 rad/s filtered
        difference.  The raw difference makes the first second chaotic (torques of
        1e3 N m that flip the vehicle), so results would hang on round-off.
    """

    q: Tuple[float, float, float] = param((1000.0, 20.0, 100.0), lo=0.0, lo_open=True,
                                          doc="diagonal of Q for [e, edot, xi] (Table 18)")
    r: float = param(3.0, lo=0.0, lo_open=True, doc="input weight R (Table 18)")
    gravity_ff: bool = param(True, doc="add m g to the z virtual control")
    setpoint_rate: str = param("filtered", choices=SetpointRate.MODES, doc="attitude-setpoint rate estimate")
    setpoint_bandwidth: float = param(50.0, lo=0.0, lo_open=True, unit="rad/s",
                                      doc="bandwidth of the filtered setpoint rate")

    def __post_init__(self) -> None:
        if isinstance(self.q, (str, bytes)) or len(self.q) != 3:
            raise ConfigError(f"lqr.q must have 3 entries (e, edot, xi), got {self.q!r}")
        check_fields(self, "lqr", skip=("gravity_ff",))
        if not isinstance(self.gravity_ff, bool):
            raise ConfigError(f"lqr.gravity_ff must be true or false, got {self.gravity_ff!r}")

    @classmethod
    def from_dict(cls, data) -> "LQRConfig":
        """Build from a mapping, rejecting unknown keys."""
        return from_mapping(cls, data)


def lqr_gain(inertia: float, q: Sequence[float] = (1000.0, 20.0, 100.0), r: float = 3.0) -> np.ndarray:
    """Gain row ``K = R^-1 B^T P`` of one channel with input gain ``1/inertia``."""
    check_positive("lqr", "inertia", inertia)
    return np.array(_gain(float(inertia), tuple(float(v) for v in q), float(r)))


@functools.lru_cache(maxsize=256)
def _gain(inertia: float, q: tuple, r: float) -> tuple:
    """:func:`lqr_gain`'s Riccati solution, solved once per distinct (inertia, q, r): the runs
    of a batch mostly share their weights.
    """
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    b = np.array([[0.0], [1.0 / inertia], [0.0]])
    p = solve_continuous_are(a, b, np.diag(np.asarray(q, dtype=float)), np.array([[r]]))
    return tuple((b.T @ p / r).ravel().tolist())


#: Gains that may differ between the runs of one batch (one value per run).
PER_RUN = ("q", "r")


def _per_run(gains_of_runs: Sequence[Sequence[np.ndarray]]) -> list:
    """Channel gains of many runs as arrays: ``[(k1[runs], k2[runs], k3[runs]) per channel]``."""
    return [tuple(np.array([float(g[i][j]) for g in gains_of_runs]) for j in range(3)) for i in range(3)]


class _Channels:
    """Three decoupled LQR channels with their integrators (gains floats, or arrays of runs)."""

    def __init__(self, gains: Sequence[np.ndarray], dt: float, per_run: bool = False):
        self.k = list(gains) if per_run else [tuple(float(v) for v in g) for g in gains]
        self.dt = dt
        self.xi = [0.0, 0.0, 0.0]

    def reset(self) -> None:
        self.xi = [0.0, 0.0, 0.0]

    def prime(self, e: Sequence[float], edot: Sequence[float], target: Sequence[float]) -> None:
        """Set the integrators so the next output equals ``target`` (bumpless transfer)."""
        for i in range(3):
            k1, k2, k3 = self.k[i]
            self.xi[i] = -(target[i] + k1 * e[i] + k2 * edot[i]) / k3

    def __call__(self, e: Sequence[float], edot: Sequence[float]) -> list:
        out = []
        for i in range(3):
            k1, k2, k3 = self.k[i]
            out.append(-k1 * e[i] - k2 * edot[i] - k3 * self.xi[i])
            self.xi[i] -= self.dt * e[i]  # xi' = x_d - x = -e
        return out


class LQRPosition(CascadePosition):
    """LQR position loop: ``u_i = -K [e, edot, xi]`` per axis, plus ``m g`` on z."""

    def __init__(self, cfg: LQRConfig, params, dt: float, inversion, batch=None, cfgs=None):
        # ``batch``: the law is plain arithmetic, so it runs on arrays of runs unchanged;
        # ``cfgs``: one config per run, each with its own weights (:data:`PER_RUN`).
        super().__init__(params, dt, inversion)
        self.cfg = cfg
        g = lqr_gain(params.m, cfg.q, cfg.r)
        self.gains = (g, g, g)
        if cfgs is None:
            self._ch = _Channels(self.gains, self.dt)
        else:
            runs = [(lqr_gain(params.m, c.q, c.r),) * 3 for c in cfgs]
            self._ch = _Channels(_per_run(runs), self.dt, per_run=True)

    def _reset(self) -> None:
        self._ch.reset()

    @staticmethod
    def _errors(x: Sequence[float], ref):
        p, v = ref.pos, ref.vel
        return (x[0] - p[0], x[2] - p[1], x[4] - p[2]), (x[1] - v[0], x[3] - v[1], x[5] - v[2])

    def prime(self, t: float, x: Sequence[float], ref, virtual: Sequence[float]) -> None:
        """Bumpless start: the first virtual controls equal ``virtual`` (ux, uy, uz) [N]."""
        e, ed = self._errors(x, ref)
        g = self.params.m * self.params.g if self.cfg.gravity_ff else 0.0
        self._ch.prime(e, ed, (virtual[0], virtual[1], virtual[2] - g))

    def virtual(self, t: float, x: Sequence[float], ref) -> Tuple[float, float, float]:
        """Virtual controls (ux, uy, uz) [N]."""
        e, ed = self._errors(x, ref)
        ux, uy, uz = self._ch(e, ed)
        if self.cfg.gravity_ff:
            uz += self.params.m * self.params.g
        return ux, uy, uz


class LQRAttitude:
    """LQR attitude loop on roll, pitch and yaw (setpoint rate per ``cfg.setpoint_rate``)."""

    def __init__(self, cfg: LQRConfig, params, dt: float, batch=None, cfgs=None):
        self.cfg, self.params, self.dt = cfg, params, float(dt)
        self.gains = tuple(lqr_gain(j, cfg.q, cfg.r) for j in (params.Ix, params.Iy, params.Iz))
        if cfgs is None:
            self._ch = _Channels(self.gains, self.dt)
        else:
            runs = [tuple(lqr_gain(j, c.q, c.r) for j in (params.Ix, params.Iy, params.Iz)) for c in cfgs]
            self._ch = _Channels(_per_run(runs), self.dt, per_run=True)
        self._rate = SetpointRate(self.dt, cfg.setpoint_rate, cfg.setpoint_bandwidth)
        self._last: Dict[str, float] = {}

    def reset(self) -> None:
        """Zero the integrators and forget the previous setpoint."""
        self._ch.reset()
        self._rate.reset()

    def prime(self, t: float, x: Sequence[float], sp: AttitudeSetpoint, torques: Sequence[float]) -> None:
        """Bumpless start: the first torques equal ``torques`` (the setpoint rate starts at 0)."""
        e = (x[6] - sp[0], x[8] - sp[1], x[10] - sp[2])
        self._ch.prime(e, (x[7], x[9], x[11]), torques)

    def step(self, t: float, x: Sequence[float], sp: AttitudeSetpoint) -> Tuple[float, float, float]:
        """Torques (u2, u3, u4) [N m]."""
        rd = self._rate(sp)
        e = (x[6] - sp[0], x[8] - sp[1], x[10] - sp[2])
        ed = (x[7] - rd[0], x[9] - rd[1], x[11] - rd[2])
        u = self._ch(e, ed)
        # exported as setpoint - state, as every law does: one diagnostics column, one sign
        self._last = {"e_phi": -e[0], "e_theta": -e[1], "e_psi": -e[2]}
        return u[0], u[1], u[2]

    def internals(self) -> Dict[str, float]:
        """Last attitude errors."""
        return dict(self._last)


register(ControllerSpec("lqr", LQRConfig, LQRPosition, LQRAttitude,
                        "LQR with integral action per channel (Table 18)",
                        (CASCADE_DIAGNOSTICS, ("e_phi", "e_theta", "e_psi"))))
