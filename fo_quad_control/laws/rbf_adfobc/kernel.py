r"""The inner loop of RBF-ADFOBC, compiled: one control step of many channels at once.

For every element ``j`` (a channel of a run) :func:`step_kernel` evaluates the law
(Eqs. 20-39 in the form of :mod:`fo_quad_control.laws.rbf_adfobc`) for the output, then
integrates the compensator and the estimates over one control period in ``n`` explicit
Euler substeps with the measurement held.  Elements are independent, so a single run
(3 channels) and a batch of runs (3 x runs) give the same numbers element for element.

The function is plain Python on floats; numba compiles it (:mod:`fo_quad_control.ops.jit`).
Without numba the same source runs interpreted (slow, same arithmetic); ``test_batch``
checks that compiled and interpreted agree bit for bit.

Layout: ``c`` (:data:`C_ROWS`, M) constants, ``centers`` / ``w2`` (nodes, M) network
centers and squared widths, ``st`` (7, M) state ``y1, y2, theta1, theta2, theta3,
theta2y, theta2z`` updated in place, ``held`` (4, M) inputs ``p - p_d, v - v_d, E, rate
product`` held over the period, ``out`` (:data:`OUT_ROWS`, M) outputs.
"""

from __future__ import annotations

import math

import numpy as np

from fo_quad_control.ops.jit import compiled, jit

__all__ = ["C_ROWS", "OUT_ROWS", "step_kernel", "step_python", "compiled", "warm_up"]

C_ROWS = ("J", "nc1", "nc2", "hb1", "hb2", "g1", "g3", "nu1", "nu2", "nu3", "gamma2", "ng2", "h", "eps",
          "tau_hat", "tc", "leak", "m2t", "p4t", "gz", "gc", "lo2", "hi2", "loy", "hiy", "loz", "hiz",
          "compensator", "nominal_coords", "rho_term", "bounded", "nodes", "substeps", "hstep")
OUT_ROWS = ("u", "z1", "z2", "alpha", "Q")


def step_python(c, centers, w2, st, held, out):
    """One control step of every element (see the module docstring)."""
    m = st.shape[1]
    for j in range(m):
        nc1, nc2, hb1, hb2 = c[1, j], c[2, j], c[3, j], c[4, j]   # row 0 (J) is only for tc, precomputed
        g1, g3, nu1, nu2, nu3 = c[5, j], c[6, j], c[7, j], c[8, j], c[9, j]
        gamma2, ng2, hh, eps, tau_hat = c[10, j], c[11, j], c[12, j], c[13, j], c[14, j]
        tc0, leak, m2t, p4t, gz, gc = c[15, j], c[16, j], c[17, j], c[18, j], c[19, j], c[20, j]
        lo2, hi2, loy, hiy, loz, hiz = c[21, j], c[22, j], c[23, j], c[24, j], c[25, j], c[26, j]
        comp, nomc, rho_on, bounded = c[27, j] != 0.0, c[28, j] != 0.0, c[29, j] != 0.0, c[30, j] != 0.0
        nodes, n, h = int(c[31, j]), int(c[32, j]), c[33, j]
        y1, y2, th1, th2, th3, th2y, th2z = st[0, j], st[1, j], st[2, j], st[3, j], st[4, j], st[5, j], st[6, j]
        e0, vv, dz, cp = held[0, j], held[1, j], held[2, j], held[3, j]
        for i in range(n):
            # --- the law at the current state
            z1 = e0 - y1
            s1 = 0.0
            for q in range(nodes):
                d = y1 - centers[q, j]
                s1 += math.exp(-2.0 * (d * d) / w2[q, j])
            alpha = nc1 * z1 - hb1 * z1 * th1 * s1 - hh * dz
            z2 = vv - alpha
            tc = tc0 if nomc else tau_hat / (2.0 * th2)
            if comp:
                z2 = z2 + tc * y2
            s2 = 0.0
            for q in range(nodes):
                d = alpha - centers[q, j]
                s2 += math.exp(-2.0 * (d * d) / w2[q, j])
            qq = nc2 * z2 - hb2 * z2 * th3 * s2
            if rho_on:
                rho = 1.0 / z2 if abs(z2) > eps else 1.0 / eps
                qq = qq + hh * z1 * rho * dz
            cpl = (th2y - th2z) * cp
            qg = qq + gz
            if i == 0:
                out[0, j] = th2 * qg - cpl
                out[1, j] = z1
                out[2, j] = z2
                out[3, j] = alpha
                out[4, j] = qq
            uc = th2 * (qq + gc) - cpl
            # --- one Euler substep of the compensator and the estimates
            d_th1 = g1 * z1 * z1 * s1 - nu1 * th1
            d_th2 = ng2 * z2 * qg - nu2 * th2
            d_th3 = g3 * z2 * z2 * s2 - nu3 * th3
            if comp:
                d_y1 = -tc * y2 - leak * y1
                d_y2 = m2t * y2 + p4t * uc
                y1 = y1 + h * d_y1
                y2 = y2 + h * d_y2
            g2c = gamma2 * z2 * cp
            th2y = th2y + h * (g2c - nu2 * th2y)
            th2z = th2z + h * (-g2c - nu2 * th2z)
            th1 = th1 + h * d_th1
            th2 = th2 + h * d_th2
            th3 = th3 + h * d_th3
            if bounded:
                if th2 < lo2:
                    th2 = lo2
                if th2 > hi2:
                    th2 = hi2
                if th2y < loy:
                    th2y = loy
                if th2y > hiy:
                    th2y = hiy
                if th2z < loz:
                    th2z = loz
                if th2z > hiz:
                    th2z = hiz
        st[0, j], st[1, j], st[2, j], st[3, j], st[4, j], st[5, j], st[6, j] = y1, y2, th1, th2, th3, th2y, th2z


step_kernel = jit(step_python)


def warm_up() -> None:
    """Compile (or load from cache) the kernel now rather than on the first control step."""
    k = len(C_ROWS)
    c = np.zeros((k, 1))
    c[31, 0] = c[32, 0] = 1.0
    step_kernel(c, np.zeros((1, 1)), np.ones((1, 1)), np.zeros((7, 1)), np.zeros((4, 1)),
                np.zeros((len(OUT_ROWS), 1)))
