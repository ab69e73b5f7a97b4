"""The odometry round trip of :mod:`fo_quad_msgs.codec` for many runs at once, compiled.

Every expression repeats the scalar codec operation for operation, so each run of a
batch sees bit-identical observations to a run alone (``test_batch``).
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from fo_quad_control.ops.jit import jit

__all__ = ["observe_state_batch", "observe_many", "observe_many_python"]

_TWO_PI = 2.0 * math.pi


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
