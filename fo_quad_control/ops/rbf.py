r"""Gaussian radial-basis-function networks (Eqs. 9-10).

:math:`S_i(x) = \exp(-\lVert x - \mu_i\rVert^2 / \eta_i^2)`; the control laws use only
:math:`S^\top S`.  Scalar inputs (each network of the paper takes one signal).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

__all__ = ["RBFNet"]


@dataclass(frozen=True)
class RBFNet:
    """A scalar-input network with ``len(centers)`` Gaussian nodes of widths ``widths``."""

    centers: Tuple[float, ...] = (-2.0, -1.0, 0.0, 1.0, 2.0)
    widths: Tuple[float, ...] = (2.0, 2.0, 2.0, 2.0, 2.0)

    def __post_init__(self) -> None:
        if len(self.centers) != len(self.widths) or not self.centers:
            raise ValueError("RBF centers and widths must be non-empty and of equal length")
        if any(not (w > 0) for w in self.widths):
            raise ValueError(f"RBF widths must be > 0, got {self.widths!r}")

    def features(self, x: float) -> list:
        """S(x): one activation per node."""
        return [math.exp(-((x - c) ** 2) / (w * w)) for c, w in zip(self.centers, self.widths)]

    def sts(self, x: float) -> float:
        """S(x)^T S(x) = sum of squared activations."""
        return sum(math.exp(-2.0 * (x - c) ** 2 / (w * w)) for c, w in zip(self.centers, self.widths))

    @staticmethod
    def evenly(n: int = 5, lo: float = -2.0, hi: float = 2.0, width: float = 2.0) -> "RBFNet":
        """``n`` nodes evenly spaced on ``[lo, hi]`` with a common width."""
        step = (hi - lo) / (n - 1) if n > 1 else 0.0
        return RBFNet(tuple(lo + i * step for i in range(n)), (width,) * n)
