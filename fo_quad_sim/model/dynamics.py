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

from fo_quad_control.params import QuadParams

__all__ = ["derivatives", "rk4_step", "rk4_many", "STATE_DIM", "INPUT_DIM", "DIST_DIM"]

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


# ---------------------------------------------------------------------------
# Many runs at once, compiled: the same operations as derivatives/rk4_step above, in the
# same order, element by element (the batched runner; test_batch checks the bits).

def _f(s, u1, u2, u3, u4, d0, d1, d2, d3, d4, d5, m, g, ix, iy, iz):
    """:func:`derivatives` of one state tuple ``s`` with disturbances ``d0..d5`` (d1..d6)."""
    x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11 = s
    sphi, cphi = math.sin(x6), math.cos(x6)
    sth, cth = math.sin(x8), math.cos(x8)
    spsi, cpsi = math.sin(x10), math.cos(x10)
    a = u1 / m
    return (x1, (sth * cphi * cpsi + sphi * spsi) * a + d0,
            x3, (sth * cphi * spsi - sphi * cpsi) * a + d1,
            x5, (cth * cphi) * a - g + d2,
            x7, (iy - iz) / ix * x9 * x11 + u2 / ix + d3,
            x9, (iz - ix) / iy * x7 * x11 + u3 / iy + d4,
            x11, (ix - iy) / iz * x7 * x9 + u4 / iz + d5)


def _stage(s, a, k):
    """``s + a * k`` element by element (one RK4 stage point)."""
    return (s[0] + a * k[0], s[1] + a * k[1], s[2] + a * k[2], s[3] + a * k[3], s[4] + a * k[4],
            s[5] + a * k[5], s[6] + a * k[6], s[7] + a * k[7], s[8] + a * k[8], s[9] + a * k[9],
            s[10] + a * k[10], s[11] + a * k[11])


def rk4_many_python(x, u, d, m, g, ix, iy, iz, h, out):
    """RK4 step of every column of ``x`` (12, runs) with inputs ``u`` (4, runs), disturbances
    ``d`` (6, runs) and each run's own parameters ``m, g, ix, iy, iz`` (arrays of ``runs``).
    """
    hh = 0.5 * h
    h6 = h / 6.0
    for r in range(x.shape[1]):
        s = (x[0, r], x[1, r], x[2, r], x[3, r], x[4, r], x[5, r], x[6, r], x[7, r], x[8, r], x[9, r],
             x[10, r], x[11, r])
        p = (u[0, r], u[1, r], u[2, r], u[3, r], d[0, r], d[1, r], d[2, r], d[3, r], d[4, r], d[5, r],
             m[r], g[r], ix[r], iy[r], iz[r])
        k1 = _f(s, *p)
        k2 = _f(_stage(s, hh, k1), *p)
        k3 = _f(_stage(s, hh, k2), *p)
        k4 = _f(_stage(s, h, k3), *p)
        for i in range(12):
            out[i, r] = s[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


from fo_quad_control.ops.jit import jit  # noqa: E402  (after the plain-Python definitions it compiles)

_f = jit(_f)
_stage = jit(_stage)
rk4_many = jit(rk4_many_python)
