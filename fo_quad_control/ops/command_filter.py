r"""Second-order command filter of command-filtered backstepping, discretized exactly.

The filter

.. math::

    \dot x_1 = x_2, \qquad \dot x_2 = -2\zeta\omega_n x_2 - \omega_n^2 (x_1 - u)

passes a command :math:`u` and also gives its derivative :math:`x_2 \approx \dot u`, so no
signal is ever differentiated numerically.  It is discretized by the zero-order hold
(matrix exponential), so with an input held over each period the samples equal the
continuous response exactly; :func:`filter_coefficients` returns the six numbers of
``x[k+1] = F x[k] + b u[k]``.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np
from scipy.linalg import expm

__all__ = ["filter_coefficients", "CommandFilter"]


def filter_coefficients(wn: float, zeta: float, dt: float) -> Tuple[float, float, float, float, float, float]:
    """``(f11, f12, f21, f22, b1, b2)`` of the zero-order-hold discretization at period ``dt``."""
    if not (wn > 0 and zeta > 0 and dt > 0):
        raise ValueError(f"command filter needs wn, zeta, dt > 0, got {wn!r}, {zeta!r}, {dt!r}")
    a = np.array([[0.0, 1.0, 0.0], [-wn * wn, -2.0 * zeta * wn, wn * wn], [0.0, 0.0, 0.0]])
    e = expm(a * dt)
    return float(e[0, 0]), float(e[0, 1]), float(e[1, 0]), float(e[1, 1]), float(e[0, 2]), float(e[1, 2])


class CommandFilter:
    """The filter of one signal: ``step(u)`` returns ``(x1, x2)`` at this sample, then advances."""

    def __init__(self, wn: float, zeta: float, dt: float, x1: float = 0.0, x2: float = 0.0):
        self.f = filter_coefficients(wn, zeta, dt)
        self.x1, self.x2 = float(x1), float(x2)

    def step(self, u: float) -> Tuple[float, float]:
        """Output ``(x1, x2)`` at this sample; the state then advances one period with ``u`` held."""
        f11, f12, f21, f22, b1, b2 = self.f
        out = (self.x1, self.x2)
        self.x1, self.x2 = f11 * self.x1 + f12 * self.x2 + b1 * u, f21 * self.x1 + f22 * self.x2 + b2 * u
        return out
