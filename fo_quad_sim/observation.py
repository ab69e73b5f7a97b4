"""What the controllers observe: the state as an odometry message carries it.

The plant reports its pose as a position and a quaternion and its twist in the body
frame (REP 103/105, see :mod:`fo_quad_msgs.convert`); the controllers rebuild the
12-state from that.  The in-process runner applies the very same round trip, so a
run in-process and a run over the node graph see bit-identical inputs.  Roll and
yaw are unwrapped next to the previous observation, so angles stay continuous.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np

from fo_quad_control.jit import jit

__all__ = ["euler_to_quat", "quat_to_euler", "euler_rates_to_body", "body_to_euler_rates", "rotation",
           "encode_state", "decode_state", "observe_state", "observe_reference", "near"]

_TWO_PI = 2.0 * math.pi


def euler_to_quat(phi: float, theta: float, psi: float) -> Tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of R = Rz(psi) Ry(theta) Rx(phi)."""
    cr, sr = math.cos(phi / 2), math.sin(phi / 2)
    cp, sp = math.cos(theta / 2), math.sin(theta / 2)
    cy, sy = math.cos(psi / 2), math.sin(psi / 2)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def near(angle: float, ref: Optional[float]) -> float:
    """``angle + 2 pi n`` closest to ``ref`` (``angle`` itself when ``ref`` is None)."""
    if ref is None:
        return angle
    return angle + _TWO_PI * round((ref - angle) / _TWO_PI)


def quat_to_euler(x: float, y: float, z: float, w: float,
                  prev: Optional[Tuple[float, float, float]] = None) -> Tuple[float, float, float]:
    """ZYX Euler angles of a quaternion; roll and yaw unwrapped next to ``prev``."""
    phi = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    s = max(-1.0, min(1.0, 2 * (w * y - z * x)))
    theta = math.asin(s)
    psi = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    if prev is not None:
        phi, psi = near(phi, prev[0]), near(psi, prev[2])
    return phi, theta, psi


def euler_rates_to_body(phi: float, theta: float, dphi: float, dtheta: float, dpsi: float):
    """Body rates (p, q, r) of ZYX Euler rates."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    return (dphi - dpsi * sth,
            dtheta * cphi + dpsi * cth * sphi,
            -dtheta * sphi + dpsi * cth * cphi)


def body_to_euler_rates(phi: float, theta: float, p: float, q: float, r: float):
    """ZYX Euler rates of body rates (singular at theta = +-pi/2)."""
    sphi, cphi = math.sin(phi), math.cos(phi)
    cth, tth = math.cos(theta), math.tan(theta)
    a = q * sphi + r * cphi
    return p + a * tth, q * cphi - r * sphi, a / cth


def rotation(phi: float, theta: float, psi: float):
    """Rotation matrix body -> world of ZYX Euler angles (rows)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return ((cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf),
            (sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf),
            (-st, ct * sf, ct * cf))


def encode_state(x: Sequence[float]) -> tuple:
    """(position 3, quaternion xyzw 4, body linear velocity 3, body rates 3) of the 12-state."""
    q = euler_to_quat(x[6], x[8], x[10])
    r = rotation(x[6], x[8], x[10])
    vw = (x[1], x[3], x[5])
    vb = tuple(r[0][i] * vw[0] + r[1][i] * vw[1] + r[2][i] * vw[2] for i in range(3))
    w = euler_rates_to_body(x[6], x[8], x[7], x[9], x[11])
    return (float(x[0]), float(x[2]), float(x[4])) + q + vb + tuple(w)


def decode_state(e: Sequence[float], prev: Optional[Sequence[float]] = None) -> list:
    """The 12-state of an encoded observation (inverse of :func:`encode_state`)."""
    prev_e = None if prev is None else (prev[6], prev[8], prev[10])
    phi, theta, psi = quat_to_euler(e[3], e[4], e[5], e[6], prev_e)
    r = rotation(phi, theta, psi)
    vb = (e[7], e[8], e[9])
    vw = [r[i][0] * vb[0] + r[i][1] * vb[1] + r[i][2] * vb[2] for i in range(3)]
    dphi, dtheta, dpsi = body_to_euler_rates(phi, theta, e[10], e[11], e[12])
    return [e[0], vw[0], e[1], vw[1], e[2], vw[2], phi, dphi, theta, dtheta, psi, dpsi]


def observe_state(x: Sequence[float], prev: Optional[Sequence[float]] = None) -> list:
    """The state as a controller rebuilds it from odometry."""
    return decode_state(encode_state(x), prev)


def observe_reference(ref, prev_yaw: Optional[float] = None):
    """The reference sample as a controller rebuilds it from the reference message
    (yaw through a quaternion; jerk is not carried).
    """
    from .trajectories import RefSample

    q = euler_to_quat(0.0, 0.0, ref.yaw)
    yaw = near(quat_to_euler(*q)[2], prev_yaw)
    return RefSample(pos=tuple(float(v) for v in ref.pos), vel=tuple(float(v) for v in ref.vel),
                     acc=tuple(float(v) for v in ref.acc), jerk=(0.0, 0.0, 0.0), yaw=yaw,
                     yaw_rate=float(ref.yaw_rate))


# ---------------------------------------------------------------------------
# The same round trip for many runs, compiled: every expression repeats the scalar one
# above operation for operation, so each run comes out bit-identical (test_batch).

def _near1(angle, ref):
    return angle + _TWO_PI * np.rint((ref - angle) / _TWO_PI)


def _rot1(phi, theta, psi):
    """:func:`rotation` as nine floats (row by row)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
            sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
            -st, ct * sf, ct * cf)


_rot = jit(_rot1)


def observe_many_python(x, prev, has_prev, out):
    """:func:`observe_state` of every column of ``x`` (12, runs) into ``out``."""
    for r in range(x.shape[1]):
        phi, theta, psi = x[6, r], x[8, r], x[10, r]
        # encode_state
        cr, sr = math.cos(phi / 2), math.sin(phi / 2)
        cp, sp = math.cos(theta / 2), math.sin(theta / 2)
        cy, sy = math.cos(psi / 2), math.sin(psi / 2)
        qx = sr * cp * cy - cr * sp * sy
        qy = cr * sp * cy + sr * cp * sy
        qz = cr * cp * sy - sr * sp * cy
        qw = cr * cp * cy + sr * sp * sy
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rot(phi, theta, psi)
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st = math.cos(theta), math.sin(theta)
        v0, v1, v2 = x[1, r], x[3, r], x[5, r]
        b0 = r00 * v0 + r10 * v1 + r20 * v2
        b1 = r01 * v0 + r11 * v1 + r21 * v2
        b2 = r02 * v0 + r12 * v1 + r22 * v2
        dphi, dtheta, dpsi = x[7, r], x[9, r], x[11, r]
        w0 = dphi - dpsi * st
        w1 = dtheta * cf + dpsi * ct * sf
        w2 = -dtheta * sf + dpsi * ct * cf
        # decode_state
        ephi = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        v = 2 * (qw * qy - qz * qx)
        lo = v if v < 1.0 else 1.0               # min(1.0, v), NaN -> 1.0 as Python's min
        s = lo if lo > -1.0 else -1.0            # max(-1.0, .)
        eth = math.asin(s)
        eps_ = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
        if has_prev:
            ephi, eps_ = _near(ephi, prev[6, r]), _near(eps_, prev[10, r])
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = _rot(ephi, eth, eps_)
        cf, sf = math.cos(ephi), math.sin(ephi)
        ct = math.cos(eth)
        tth = math.tan(eth)
        a = w1 * sf + w2 * cf
        out[0, r], out[2, r], out[4, r] = x[0, r], x[2, r], x[4, r]
        out[1, r] = r00 * b0 + r01 * b1 + r02 * b2
        out[3, r] = r10 * b0 + r11 * b1 + r12 * b2
        out[5, r] = r20 * b0 + r21 * b1 + r22 * b2
        out[6, r], out[7, r] = ephi, w0 + a * tth
        out[8, r], out[9, r] = eth, w1 * cf - w2 * sf
        out[10, r], out[11, r] = eps_, a / ct


_near = jit(_near1)
observe_many = jit(observe_many_python)


def observe_state_batch(x: np.ndarray, prev: Optional[np.ndarray] = None) -> np.ndarray:
    """:func:`observe_state` of many runs: ``x`` and the result are (12, runs) arrays."""
    out = np.empty_like(x)
    observe_many(x, x if prev is None else prev, prev is not None, out)
    return out
