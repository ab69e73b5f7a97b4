"""The state codec: the 12-state as an odometry message carries it, and back.

The plant reports its pose as a position and a quaternion and its twist in the body
frame (REP 103/105, see :mod:`fo_quad_msgs.convert`); the controllers rebuild the
12-state from that.  The in-process runner applies the very same round trip, so a
run in-process and a run over the node graph see bit-identical inputs.  Roll and
yaw are unwrapped next to the previous observation, so angles stay continuous.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

from .reference import RefSample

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
    q = euler_to_quat(0.0, 0.0, ref.yaw)
    yaw = near(quat_to_euler(*q)[2], prev_yaw)
    return RefSample(pos=tuple(float(v) for v in ref.pos), vel=tuple(float(v) for v in ref.vel),
                     acc=tuple(float(v) for v in ref.acc), jerk=(0.0, 0.0, 0.0), yaw=yaw,
                     yaw_rate=float(ref.yaw_rate))
