"""Six-degree-of-freedom quadrotor model (Eq. 11) and a fixed-step RK4 integrator.

State ordering follows the paper: ``x = [x, xdot, y, ydot, z, zdot, phi, phidot,
theta, thetadot, psi, psidot]`` (positions in m, angles in rad, ZYX Euler angles,
world z up).  Inputs ``u = [u1, u2, u3, u4]``: total thrust [N] and the three body
torques [N m].  Disturbances ``d = [d1..d6]`` are accelerations added to the six
second-order equations (m/s^2 for d1..d3, rad/s^2 for d4..d6).

The functions accept either plain floats (``xp=math``, the fast single-run path) or
numpy arrays whose first axis indexes the state (``xp=numpy``, batched runs).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

from .params import QuadParams

__all__ = ["derivatives", "rk4_step", "STATE_DIM", "INPUT_DIM", "DIST_DIM"]

STATE_DIM = 12
INPUT_DIM = 4
DIST_DIM = 6


def derivatives(x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], p: QuadParams,
                xp: Any = math) -> list:
    """Right-hand side of Eq. 11, ``xdot = f(x, u, d)``.

    Parameters
    ----------
    x : sequence of 12 floats (or arrays)
        State, paper ordering.
    u : sequence of 4
        Inputs already delayed, i.e. ``u_i(t - tau_i)``.
    d : sequence of 6
        Disturbance accelerations.
    p : QuadParams
        Plant parameters (may differ from the controller's nominal ones).
    xp : module
        ``math`` for floats, ``numpy`` for arrays.

    Returns
    -------
    list of 12
        The state derivative.
    """
    _, vx, _, vy, _, vz, phi, p_dot, theta, t_dot, psi, y_dot = x
    u1, u2, u3, u4 = u
    sphi, cphi = xp.sin(phi), xp.cos(phi)
    sth, cth = xp.sin(theta), xp.cos(theta)
    spsi, cpsi = xp.sin(psi), xp.cos(psi)
    a = u1 / p.m
    return [
        vx,
        (sth * cphi * cpsi + sphi * spsi) * a + d[0],
        vy,
        (sth * cphi * spsi - sphi * cpsi) * a + d[1],
        vz,
        (cth * cphi) * a - p.g + d[2],
        p_dot,
        (p.Iy - p.Iz) / p.Ix * t_dot * y_dot + u2 / p.Ix + d[3],
        t_dot,
        (p.Iz - p.Ix) / p.Iy * p_dot * y_dot + u3 / p.Iy + d[4],
        y_dot,
        (p.Ix - p.Iy) / p.Iz * p_dot * t_dot + u4 / p.Iz + d[5],
    ]


def rk4_step(x: Sequence[Any], u: Sequence[Any], d: Sequence[Any], p: QuadParams, h: float,
             xp: Any = math, f: Callable[..., list] = derivatives) -> list:
    """Advance the state by one RK4 step of length ``h`` with ``u`` and ``d`` held (ZOH)."""
    k1 = f(x, u, d, p, xp)
    x2 = [xi + 0.5 * h * ki for xi, ki in zip(x, k1)]
    k2 = f(x2, u, d, p, xp)
    x3 = [xi + 0.5 * h * ki for xi, ki in zip(x, k2)]
    k3 = f(x3, u, d, p, xp)
    x4 = [xi + h * ki for xi, ki in zip(x, k3)]
    k4 = f(x4, u, d, p, xp)
    h6 = h / 6.0
    return [xi + h6 * (a + 2.0 * b + 2.0 * c + e) for xi, a, b, c, e in zip(x, k1, k2, k3, k4)]
