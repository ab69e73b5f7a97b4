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

from typing import Dict, Sequence, Tuple

from fo_quad_control.contract import CASCADE_DIAGNOSTICS, AttitudeSetpoint, ControllerSpec, register
from fo_quad_control.laws.cascade import CascadePosition
from fo_quad_control.laws.rbf_adfobc.batch import (ATT_CHANNEL_SIGNALS, CHANNEL_SIGNALS, RBFAttitudeBatch,
                                                    RBFPositionBatch)
from fo_quad_control.laws.rbf_adfobc.config import RBFADFOBCConfig
from fo_quad_control.laws.rbf_adfobc.predictor import PredictorAttitude, PredictorPosition
from fo_quad_control.laws.rbf_adfobc.predictor_kernel import AO_ROWS, PO_ROWS

__all__ = ["RBFPosition", "RBFAttitude", "position_loop", "attitude_loop"]


class RBFPosition(CascadePosition):
    """RBF-ADFOBC position loop (x, y, z) followed by the Eq. 15 inversion (one run)."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float, inversion):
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
        """The inversion's signals plus z1, z2, alpha, E and the estimates per channel."""
        out = super().internals()
        out.update(self.loop.internals(("x", "y", "z")))
        return out


class RBFAttitude:
    """RBF-ADFOBC attitude loop (roll, pitch, yaw) with the gyroscopic estimates (one run)."""

    def __init__(self, cfg: RBFADFOBCConfig, params, dt: float):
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


def position_loop(cfg: RBFADFOBCConfig, params, dt: float, inversion):
    """The position loop of ``cfg.variant``: our predictor variant, or the paper's structure."""
    if cfg.variant == "predictor":
        return PredictorPosition(cfg, params, dt, inversion)
    return RBFPosition(cfg, params, dt, inversion)


def attitude_loop(cfg: RBFADFOBCConfig, params, dt: float):
    """The attitude loop of ``cfg.variant``."""
    if cfg.variant == "predictor":
        return PredictorAttitude(cfg, params, dt)
    return RBFAttitude(cfg, params, dt)


def _diagnostics():
    pos = {f"{c}.{s}" for c in ("x", "y", "z") for s in CHANNEL_SIGNALS} | set(PO_ROWS[3:])
    att = {f"{c}.{s}" for c in ("roll", "pitch", "yaw") for s in CHANNEL_SIGNALS + ATT_CHANNEL_SIGNALS}
    return (tuple(CASCADE_DIAGNOSTICS) + tuple(sorted(pos)), tuple(sorted(att | set(AO_ROWS[3:]))))


register(ControllerSpec("rbf_adfobc", RBFADFOBCConfig, position_loop, attitude_loop,
                        "RBF-ADFOBC, adaptive fractional-order backstepping (Sections 3-4)", _diagnostics()))
