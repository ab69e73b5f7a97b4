"""Shared pieces of the cascade: the outer loop's Eq. 15 step and the inner loop's
setpoint differentiation.

Laws implement only what differs: the position loop's virtual controls
``(ux, uy, uz)`` [N] and the attitude loop's torques.
"""

from __future__ import annotations

import math
from typing import Dict, Sequence, Tuple

from fo_quad_control.contract import AttitudeSetpoint, PositionCommand
from fo_quad_control.ops.inversion import InversionConfig, invert

__all__ = ["CascadePosition", "SetpointRate"]


class CascadePosition:
    """Base of every position loop: virtual controls, then the Eq. 15 inversion.

    Subclasses define ``virtual(t, x, ref) -> (ux, uy, uz)`` and ``_reset()``.
    """

    def __init__(self, params, dt: float, inversion: InversionConfig):
        self.params = params
        self.dt = float(dt)
        self.inversion = inversion
        self.clip_count = 0
        self._last: Dict[str, float] = {}
        self.last_virtual = None

    def reset(self) -> None:
        """Return to the initial condition."""
        self.clip_count = 0
        self._last = {}
        self.last_virtual = None
        self._reset()

    def _reset(self) -> None:  # pragma: no cover - overridden
        pass

    def virtual(self, t: float, x: Sequence[float], ref) -> Tuple[float, float, float]:
        """Virtual controls (ux, uy, uz) [N] of the law; the subclass defines them."""
        raise NotImplementedError

    def inversion_attitude(self, x: Sequence[float]):
        """Roll and pitch [rad] the Eq. 15 inversion divides by: the measured ones (the paper's).

        Called after :meth:`virtual`; a law may name others (arrays in a batch).
        """
        return x[6], x[8]

    def step(self, t: float, x: Sequence[float], ref) -> PositionCommand:
        """One control step: Eq. 13 virtual controls, Eq. 15 inversion."""
        ux, uy, uz = self.virtual(t, x, ref)
        psi = ref.yaw if self.inversion.yaw_source == "desired" else x[10]
        phi, theta = self.inversion_attitude(x)
        res = invert(ux, uy, uz, phi, theta, psi, self.inversion)
        if res.clipped:
            self.clip_count += 1
        self.last_virtual = (ux, uy, uz)
        self._last.update(ux=ux, uy=uy, uz=uz, clipped=float(res.clipped))
        return PositionCommand(res.u1, AttitudeSetpoint(res.phi_d, res.theta_d, ref.yaw), res.clipped)

    def internals(self) -> Dict[str, float]:
        """Last virtual controls and clip state."""
        out = dict(self._last)
        out["clip_count"] = float(self.clip_count)
        return out


class SetpointRate:
    """Rate of the attitude setpoint, estimated inside the attitude loop.

    The attitude loop receives only the setpoint angles, so it differentiates them
    itself.  ``mode``:

    * ``"zero"`` -- no setpoint rate (the derivative acts on the measured rate only);
    * ``"difference"`` -- backward difference ``(sp[k] - sp[k-1]) / dt``;
    * ``"filtered"`` -- backward difference through a first-order low-pass of
      bandwidth ``bandwidth`` [rad/s] (a dirty derivative).

    The first sample's rate is zero in every mode.
    """

    MODES = ("zero", "difference", "filtered")

    def __init__(self, dt: float, mode: str = "difference", bandwidth: float = 50.0):
        if mode not in self.MODES:
            raise ValueError(f"setpoint_rate must be one of {self.MODES}, got {mode!r}")
        self.dt = float(dt)
        self.mode = mode
        self.alpha = 1.0 - math.exp(-bandwidth * self.dt)
        self.reset()

    def reset(self) -> None:
        """Forget the previous setpoint."""
        self._prev = None
        self._rate = (0.0, 0.0, 0.0)

    def __call__(self, sp: AttitudeSetpoint) -> Tuple[float, float, float]:
        """Return the setpoint rates [rad/s]."""
        prev, self._prev = self._prev, sp
        if prev is None or self.mode == "zero":
            return 0.0, 0.0, 0.0
        inv = 1.0 / self.dt
        raw = ((sp[0] - prev[0]) * inv, (sp[1] - prev[1]) * inv, (sp[2] - prev[2]) * inv)
        if self.mode == "difference":
            return raw
        a = self.alpha
        self._rate = tuple(r + a * (v - r) for r, v in zip(self._rate, raw))
        return self._rate
