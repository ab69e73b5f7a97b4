"""Position-to-attitude inversion (Eq. 15) with thrust and tilt clipping.

Given the virtual controls ``(ux, uy, uz)`` of the position loop (Eq. 13, forces in N),
the measured roll and pitch and a yaw ``psi``:

    u1      = uz / (cos(theta) cos(phi))
    phi_d   = asin((ux sin(psi) - uy cos(psi)) / u1)
    theta_d = asin((ux - u1 sin(phi) sin(psi)) / (u1 cos(phi) cos(psi)))

The yaw used here is the desired yaw ``psi_d`` (the paper's choice, ``yaw_source =
"desired"``) or the measured yaw (``"measured"``).  Both arcsine arguments are clipped
to ``[-sin(max_tilt), sin(max_tilt)]`` and u1 to ``[u1_min, u1_max]``; every clipped step is
reported, and the result is always finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Optional

import numpy as np

from fo_quad_control.ops.jit import jit
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import param

__all__ = ["InversionConfig", "InversionResult", "invert"]

_EPS = 1e-9


@dataclass(frozen=True)
class InversionConfig:
    """Limits of the Eq. 15 inversion.

    Attributes
    ----------
    max_tilt : float
        Largest commanded roll/pitch [rad], in (0, pi/2].  The arcsine arguments
        are clipped to +-sin(max_tilt).
    u1_min, u1_max : float or None
        Thrust limits [N]; None means unlimited.  The defaults are unlimited
        because the paper's baseline tables are only reproduced with an unsaturated
        thrust (docs/findings.md); a physical vehicle wants ``u1_min = 0``.
    yaw_source : str
        ``"desired"`` (the paper's Eq. 15) or ``"measured"``.
    """

    max_tilt: float = param(math.pi / 2, lo=0.0, hi=math.pi / 2, lo_open=True, unit="rad",
                            doc="tilt limit of the Eq. 15 inversion")
    u1_max: Optional[float] = param(None, lo=0.0, lo_open=True, unit="N", doc="thrust ceiling (None: none)")
    yaw_source: str = param("desired", choices=("desired", "measured"), doc="yaw used by the Eq. 15 inversion")
    u1_min: Optional[float] = param(None, unit="N", doc="thrust floor (None: none)")

    def __post_init__(self) -> None:
        if not (0 < self.max_tilt <= math.pi / 2):
            raise ConfigError(f"max_tilt must lie in (0, pi/2] rad, got {self.max_tilt!r}")
        if self.u1_max is not None and not self.u1_max > 0:
            raise ConfigError(f"u1_max must be > 0 N (or unlimited), got {self.u1_max!r}")
        lo = -math.inf if self.u1_min is None else self.u1_min
        hi = math.inf if self.u1_max is None else self.u1_max
        if not (lo < hi and (self.u1_max is None or math.isfinite(hi))
                and (self.u1_min is None or math.isfinite(lo))):
            raise ConfigError(f"thrust limits must satisfy u1_min < u1_max (None = unlimited), "
                             f"got u1_min={self.u1_min!r}, u1_max={self.u1_max!r}")
        object.__setattr__(self, "_lo", lo)
        object.__setattr__(self, "_hi", hi)
        if self.yaw_source not in ("desired", "measured"):
            raise ConfigError(f"yaw_source must be 'desired' or 'measured', got {self.yaw_source!r}")


class InversionResult(NamedTuple):
    """Thrust and attitude setpoint; ``clipped`` tells whether any limit acted."""

    u1: float
    phi_d: float
    theta_d: float
    clipped: bool


def invert(ux: float, uy: float, uz: float, phi: float, theta: float, psi: float,
           cfg: InversionConfig) -> InversionResult:
    """Apply Eq. 15 with clipping; ``psi`` is the yaw chosen by ``cfg.yaw_source``."""
    return InversionResult(*_invert1(ux, uy, uz, phi, theta, psi, cfg._lo, cfg._hi, cfg.max_tilt))


def _invert1(ux, uy, uz, phi, theta, psi, lo, hi, max_tilt):
    """Eq. 15 on plain floats: (u1, phi_d, theta_d, clipped).

    :func:`invert` calls it as it is; :func:`invert_batch` calls it compiled, once per run.
    """
    clipped = False
    cphi = math.cos(phi)
    den = math.cos(theta) * cphi
    if abs(den) < _EPS or not math.isfinite(uz):
        u1 = 0.0 if not math.isfinite(uz) else uz / math.copysign(_EPS, den)
    else:
        u1 = uz / den
    if u1 != u1:
        u1, clipped = 0.0, True
    elif u1 < lo:
        u1, clipped = lo, True
    elif u1 > hi:
        u1, clipped = hi, True
    lim = math.sin(max_tilt)
    spsi, cpsi = math.sin(psi), math.cos(psi)
    if abs(u1) < _EPS:
        return u1, 0.0, 0.0, True
    arg_phi = (ux * spsi - uy * cpsi) / u1
    if not (-lim <= arg_phi <= lim):
        if math.isfinite(arg_phi):
            m = arg_phi if arg_phi < lim else lim          # min(lim, arg_phi)
            arg_phi = m if m > -lim else -lim              # max(-lim, .)
        else:
            arg_phi = 0.0
        clipped = True
    den_t = u1 * cphi * cpsi
    arg_th = (ux - u1 * math.sin(phi) * spsi) / den_t if abs(den_t) > _EPS else math.copysign(lim, ux)
    if not (-lim <= arg_th <= lim):
        if math.isfinite(arg_th):
            m = arg_th if arg_th < lim else lim
            arg_th = m if m > -lim else -lim
        else:
            arg_th = 0.0
        clipped = True
    return u1, math.asin(arg_phi), math.asin(arg_th), clipped


_invert1_c = jit(_invert1)


def _invert_many(ux, uy, uz, phi, theta, psi, lo, hi, max_tilt, out, clipped):
    for r in range(ux.shape[0]):
        a, b, c, k = _invert1_c(ux[r], uy[r], uz[r], phi[r], theta[r], psi[r], lo, hi, max_tilt)
        out[0, r], out[1, r], out[2, r] = a, b, c
        clipped[r] = k


_invert_many_c = jit(_invert_many)


def invert_batch(ux, uy, uz, phi, theta, psi, cfg: InversionConfig):
    """:func:`invert` of many runs at once (arrays of shape ``(runs,)``; ``psi`` may be a float).

    Returns ``(u1, phi_d, theta_d, clipped)`` arrays, each element bit-identical to
    :func:`invert` of that run (same branches, compiled).
    """
    n = len(ux)
    out = np.empty((3, n))
    clipped = np.empty(n, dtype=np.bool_)
    psi = np.broadcast_to(np.asarray(psi, dtype=float), (n,))
    _invert_many_c(np.ascontiguousarray(ux, dtype=float), np.ascontiguousarray(uy, dtype=float),
                   np.ascontiguousarray(uz, dtype=float), np.ascontiguousarray(phi, dtype=float),
                   np.ascontiguousarray(theta, dtype=float), np.ascontiguousarray(psi), float(cfg._lo), float(cfg._hi),
                   float(cfg.max_tilt), out, clipped)
    return out[0], out[1], out[2], clipped
