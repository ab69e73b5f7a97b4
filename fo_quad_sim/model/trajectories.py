"""Reference trajectories in closed form: position, velocity, acceleration, jerk and yaw.

The paper's helix (Section 5): ``xd = 4 sin(0.5 t)``, ``yd = 4 cos(0.5 t)``,
``zd = 0.2 t``, with the desired yaw ``psi_d = pi``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Dict

from fo_quad_msgs.reference import RefSample

__all__ = ["RefSample", "Helix", "Hover", "FigureEight", "TRAJECTORIES", "make_trajectory"]


@dataclass(frozen=True)
class Helix:
    """The paper's helix: radius ``radius`` [m], angular rate ``omega`` [rad/s], climb ``climb`` [m/s]."""

    radius: float = 4.0
    omega: float = 0.5
    climb: float = 0.2
    yaw: float = math.pi

    def __call__(self, t: float) -> RefSample:
        """The reference sample at time ``t`` [s]."""
        r, w = self.radius, self.omega
        s, c = math.sin(w * t), math.cos(w * t)
        return RefSample(
            pos=(r * s, r * c, self.climb * t),
            vel=(r * w * c, -r * w * s, self.climb),
            acc=(-r * w * w * s, -r * w * w * c, 0.0),
            jerk=(-r * w ** 3 * c, r * w ** 3 * s, 0.0),
            yaw=self.yaw,
        )


@dataclass(frozen=True)
class Hover:
    """Hold a fixed point ``(x, y, z)`` with yaw ``yaw``."""

    x: float = 0.0
    y: float = 0.0
    z: float = 1.0
    yaw: float = math.pi

    def __call__(self, t: float) -> RefSample:
        """The reference sample at time ``t`` [s]."""
        zero = (0.0, 0.0, 0.0)
        return RefSample(pos=(self.x, self.y, self.z), vel=zero, acc=zero, jerk=zero, yaw=self.yaw)


@dataclass(frozen=True)
class FigureEight:
    """Lemniscate of Gerono at height ``height``: ``x = a sin(w t)``, ``y = a sin(w t) cos(w t)``."""

    a: float = 2.0
    omega: float = 0.5
    height: float = 1.0
    yaw: float = math.pi

    def __call__(self, t: float) -> RefSample:
        """The reference sample at time ``t`` [s]."""
        a, w = self.a, self.omega
        s1, c1 = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
        # y = (a/2) sin(2wt)
        return RefSample(
            pos=(a * s1, 0.5 * a * s2, self.height),
            vel=(a * w * c1, a * w * c2, 0.0),
            acc=(-a * w * w * s1, -2 * a * w * w * s2, 0.0),
            jerk=(-a * w ** 3 * c1, -4 * a * w ** 3 * c2, 0.0),
            yaw=self.yaw,
        )


TRAJECTORIES: Dict[str, Callable[..., Callable[[float], RefSample]]] = {
    "helix": Helix,
    "hover": Hover,
    "figure8": FigureEight,
}


def make_trajectory(name: str, **kwargs: float) -> Callable[[float], RefSample]:
    """Build a trajectory by name (``helix``, ``hover``, ``figure8``)."""
    try:
        cls = TRAJECTORIES[name]
    except KeyError:
        raise ValueError(f"trajectory must be one of {sorted(TRAJECTORIES)}, got {name!r}") from None
    return cls(**kwargs)
