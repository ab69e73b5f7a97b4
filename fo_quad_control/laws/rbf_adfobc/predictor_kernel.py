r"""The predictor variant of RBF-ADFOBC, compiled: one control step of many runs at once.

Two kernels, each a flat loop over runs ``j`` on float arrays (numba compiles them through
:mod:`fo_quad_control.ops.jit`; uncompiled they run the same arithmetic, bit for bit):

* :func:`position_step` -- the x, y, z channels of one run: learning observer, delay
  models, state prediction of the vertical channel, fractional term, command-filtered
  backstepping, smooth tilt and thrust saturation; writes the virtual controls
  ``(ux, uy, uz)`` [N] for the Eq. 15 inversion.
* :func:`attitude_step` -- roll, pitch, yaw: setpoint filter, optional torque
  prediction, learning observer, command-filtered backstepping; writes ``(u2, u3, u4)``.

:func:`push` appends this step's commands to a run's command history (a ring of the
commands and of their running sums, so any window sum costs O(1)).

The arithmetic is documented in :mod:`fo_quad_control.laws.rbf_adfobc.predictor`; the
array layouts are the ``*_ROWS`` tuples below (rows of the ``(rows, runs)`` arrays).
"""

from __future__ import annotations

import math

from fo_quad_control.ops.jit import jit

__all__ = ["PC_ROWS", "PS_ROWS", "PI_ROWS", "PO_ROWS", "AC_ROWS", "AS_ROWS", "AI_ROWS", "AO_ROWS",
           "position_step", "attitude_step", "push"]

#: Position constants.
PC_ROWS = ("m", "g", "T", "k", "f11", "f12", "f21", "f22", "b1", "b2", "h", "r", "frac", "caputo",
           "L", "gw", "rw", "gm", "rlo", "rhi", "tan_tilt", "az_min", "amax", "tau_on", "tau_step", "ncand",
           "tau_rate", "tau_forget", "tau_contrast", "tau_max", "nodes", "nmodes", "fo_direct", "ring", "yaw_fix")
#: Position state.
PS_ROWS = ("xf1x", "xf1y", "xf1z", "xf2x", "xf2y", "xf2z", "xi1x", "xi1y", "xi1z", "xi2x", "xi2y", "xi2z",
           "vhx", "vhy", "vhz", "rho", "tau", "k", "e0x", "e0y", "e0z", "fupx", "fupy", "fupz",
           "dirx", "diry", "dirz", "vpx", "vpy", "vpz", "fhx", "fhy", "fhz", "cz", "agree")
#: Position inputs.
PI_ROWS = ("px", "py", "pz", "vx", "vy", "vz", "phi", "theta", "psi", "pdx", "pdy", "pdz", "vdx", "vdy", "vdz",
           "adx", "ady", "adz", "t", "psid")
#: Position outputs (the virtual controls first, then diagnostics).
PO_ROWS = ("ux", "uy", "uz", "tau_est", "z_pred", "vz_pred", "ex", "ey", "ez", "fhat_x", "fhat_y", "fhat_z",
           "mass_est", "Ex", "Ey", "Ez", "xi1x", "xi1y", "xi1z", "xi2x", "xi2y", "xi2z", "contrast", "sat",
           "phi_inv", "theta_inv")

#: Attitude constants (per axis a = 0, 1, 2 the inertia and gyroscopic coefficient).
AC_ROWS = ("I0", "I1", "I2", "gy0", "gy1", "gy2", "T", "k", "f11", "f12", "f21", "f22", "b1", "b2", "wn2",
           "zw2", "L", "gw", "rw", "gi", "rlo", "rhi", "nd", "nodes", "ring",
           "yf11", "yf12", "yf21", "yf22", "yb1", "yb2", "ywn2", "yzw2",
           "vf11", "vf12", "vf21", "vf22", "vb1", "vb2")
#: Attitude state.
AS_ROWS = ("s1a", "s1b", "s1c", "s2a", "s2b", "s2c", "xf1a", "xf1b", "xf1c", "xf2a", "xf2b", "xf2c",
           "xi1a", "xi1b", "xi1c", "wha", "whb", "whc", "rhoa", "rhob", "rhoc", "k",
           "gpa", "gpb", "gpc", "wpa", "wpb", "wpc", "fha", "fhb", "fhc")
#: Attitude inputs: angles, rates, setpoint.
AI_ROWS = ("phi", "theta", "psi", "p", "q", "r", "spa", "spb", "spc")
#: Attitude outputs.
AO_ROWS = ("u2", "u3", "u4", "e_phi", "e_theta", "e_psi", "fhat_phi", "fhat_theta", "fhat_psi",
           "inertia_est_phi", "inertia_est_theta", "inertia_est_psi")


def _project_ball(W, a, j, n, radius):
    """Scale row ``W[a, :n, j]`` back onto the ball of ``radius`` if it left it."""
    n2 = 0.0
    for q in range(n):
        n2 += W[a, q, j] * W[a, q, j]
    if n2 > radius * radius:
        s = radius / math.sqrt(n2)
        for q in range(n):
            W[a, q, j] = W[a, q, j] * s


_project_ball_c = jit(_project_ball)


def _features(S, x, centers, w2, j, nodes):
    """Gaussian nodes of ``x`` into ``S[:nodes]`` and the bias node ``S[nodes] = 1``."""
    for q in range(nodes):
        d = x - centers[q, j]
        S[q] = math.exp(-(d * d) / w2[q, j])
    S[nodes] = 1.0


_features_c = jit(_features)


def _learn(W, S, a, j, x, res, update, centers, w2, nodes, rate, radius):
    """One step of network ``a`` of run ``j``: features of ``x``, the weights moved along
    ``rate * S * res`` and projected onto the ball (when ``update``); returns ``W^T S``.
    """
    _features_c(S, x, centers, w2, j, nodes)
    if update:
        for q in range(nodes + 1):
            W[a, q, j] = W[a, q, j] + rate * S[q] * res
        _project_ball_c(W, a, j, nodes + 1, radius)
    f = 0.0
    for q in range(nodes + 1):
        f += W[a, q, j] * S[q]
    return f


_learn_c = jit(_learn)


def _window(P1, P2, k, n, L, j, c):
    """Sum over the commands ``k-n .. k-1`` of channel ``c``: ``(sum u, sum u (k - 1/2 - i))``."""
    if n <= 0:
        return 0.0, 0.0
    hi = (k - 1) % L
    lo = (k - 1 - n) % L
    s1 = P1[hi, c, j] - P1[lo, c, j]
    si = P2[hi, c, j] - P2[lo, c, j]
    return s1, (k - 0.5) * s1 - si


_window_c = jit(_window)


def _push(U, P1, P2, j, c, k, u, L):
    """Append command ``u`` of step ``k`` to channel ``c`` of run ``j``."""
    s = k % L
    p = (k - 1) % L
    U[s, c, j] = u
    P1[s, c, j] = P1[p, c, j] + u
    P2[s, c, j] = P2[p, c, j] + k * u


_push_c = jit(_push)


def push_python(U, P1, P2, u, k, L, cz):
    """Append this step's thrust ``u`` (runs) at step ``k``: channel 0 u1, channel 1 its expected vertical part."""
    for j in range(u.shape[0]):
        _push_c(U, P1, P2, j, 0, int(k[j]), u[j], L)
        _push_c(U, P1, P2, j, 1, int(k[j]), u[j] * cz[j], L)


push = jit(push_python)


def _smooth_max(a, lo, delta):
    """max(a, lo) with the corner rounded over ``lo -+ delta`` (C1; exactly ``a`` above ``lo + delta``)."""
    if a >= lo + delta:
        return a
    if a <= lo - delta:
        return lo
    d = a - lo + delta
    return lo + d * d / (4.0 * delta)


_smooth_max_c = jit(_smooth_max)


def position_python(c, st, W, centers, w2, fo, cand, U, P1, P2, inp, out, S):
    """One position step of every run (see the module docstrings)."""
    R = st.shape[1]
    for j in range(R):
        m, g, T, kk = c[0, j], c[1, j], c[2, j], c[3, j]
        f11, f12, f21, f22, b1, b2 = c[4, j], c[5, j], c[6, j], c[7, j], c[8, j], c[9, j]
        hh, rr, frac, caputo = c[10, j], c[11, j], c[12, j] != 0.0, c[13, j] != 0.0
        Lo, gw, rw, gm, rlo, rhi = c[14, j], c[15, j], c[16, j], c[17, j], c[18, j], c[19, j]
        tan_tilt, az_min, amax = c[20, j], c[21, j], c[22, j]
        tau_on, tau_step, ncand = c[23, j] != 0.0, c[24, j], int(c[25, j])
        tau_rate, tau_forget, tau_contrast, tau_max = c[26, j], c[27, j], c[28, j], c[29, j]
        nodes, nmodes, fo_direct, L = int(c[30, j]), int(c[31, j]), c[32, j], int(c[33, j])
        yaw_fix = c[34, j] != 0.0
        k = int(st[17, j])
        t = inp[18, j]
        phi, theta, psi = inp[6, j], inp[7, j], inp[8, j]
        cphi, sphi, cth, sth, cpsi, spsi = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), \
            math.cos(psi), math.sin(psi)
        rho = st[15, j]
        tau = st[16, j]
        # --- learning observer: propagate over the last period, then learn from the residual
        nh = int(round(tau / T))
        u_app = U[(k - 1 - nh) % L, 0, j]
        for a in range(3):
            v = inp[3 + a, j]
            if k > 0:
                acc = rho * st[24 + a, j] * u_app / m + st[30 + a, j] + Lo * (st[27 + a, j] - st[12 + a, j])
                if a == 2:
                    acc -= g
                st[12 + a, j] = st[12 + a, j] + T * acc
            else:
                st[12 + a, j] = v
            res = v - st[12 + a, j]
            st[30 + a, j] = _learn_c(W, S, a, j, v, res, k > 0, centers, w2, nodes, T * gw, rw)
            if k > 0 and a < 2 and st[34, j] != 0.0:
                # horizontal only (there the thrust changes sign, a bias cannot stand in for
                # the mass), and only while the delay estimate agrees with the best delay model
                rho = rho + T * gm * st[24 + a, j] * u_app / m * res
        if rho < rlo:
            rho = rlo
        if rho > rhi:
            rho = rhi
        st[15, j] = rho
        # --- delay models (vertical channel): residual energy of each candidate delay
        contrast = 0.0
        if tau_on:
            vz = inp[5, j]
            jmin, imin, jsum = 1e300, 0, 0.0
            for i in range(ncand):
                ni = int(round(i * tau_step / T))
                if k > 0:
                    ui = U[(k - 1 - ni) % L, 0, j]
                    acc = (rho * st[26, j] * ui / m - g + cand[1, i, j]
                           + Lo * (st[29, j] - cand[0, i, j]))
                    cand[0, i, j] = cand[0, i, j] + T * acc
                else:
                    cand[0, i, j] = vz
                ri = vz - cand[0, i, j]
                if k > 0:
                    cand[1, i, j] = cand[1, i, j] + T * gw * ri
                cand[2, i, j] = cand[2, i, j] + tau_forget * (ri * ri - cand[2, i, j])
                jsum += cand[2, i, j]
                if cand[2, i, j] < jmin:
                    jmin, imin = cand[2, i, j], i
            # (1e-4 m/s)^2 of residual is "fits": when every model fits (or none has seen
            # anything yet) the contrast is 0 and the estimate holds
            floor = 1e-8
            contrast = 1.0 - (jmin + floor) / (jsum / ncand + floor)
            if contrast > tau_contrast:
                best = imin * 1.0
                if 0 < imin < ncand - 1:
                    jl, jc, jr = cand[2, imin - 1, j], cand[2, imin, j], cand[2, imin + 1, j]
                    den = jl - 2.0 * jc + jr
                    if den > 0.0:
                        best = imin + 0.5 * (jl - jr) / den
                st[34, j] = 1.0 if abs(best * tau_step - tau) < 2.0 * tau_step else 0.0
                tau = tau + T * tau_rate * (best * tau_step - tau)
                if tau < 0.0:
                    tau = 0.0
                if tau > tau_max:
                    tau = tau_max
                st[16, j] = tau
        # --- prediction of the vertical channel over the commands not yet applied
        nh = int(round(tau / T))
        th = nh * T
        s1, sw = _window_c(P1, P2, k, nh, L, j, 1)
        kz = rho / m
        az0 = st[32, j] - g
        pz, vz = inp[2, j], inp[5, j]
        vz_p = vz + T * (kz * s1 + nh * az0)
        pz_p = pz + vz * th + T * T * (kz * sw + az0 * (nh * nh) * 0.5)
        # --- errors (z against the reference advanced by the same horizon)
        pdz = inp[11, j] + inp[14, j] * th + 0.5 * inp[17, j] * th * th
        vdz = inp[14, j] + inp[17, j] * th
        e_p = (inp[0, j] - inp[9, j], inp[1, j] - inp[10, j], pz_p - pdz)
        vel = (inp[3, j], inp[4, j], vz_p)
        vd = (inp[12, j], inp[13, j], vdz)
        if k == 0:
            for a in range(3):
                st[18 + a, j] = e_p[a]
        dec = math.exp(-rr * t)
        ades = [0.0, 0.0, 0.0]
        alpha0 = [0.0, 0.0, 0.0]
        for a in range(3):
            e1 = e_p[a]
            E = 0.0
            if frac:
                uf = e1 - st[18 + a, j] if caputo else e1
                y = fo_direct * uf
                for q in range(nmodes):
                    fo[0, a, q, j] = fo[2, 0, q, j] * fo[0, a, q, j] + fo[3, 0, q, j] * (uf + st[21 + a, j])
                    y += fo[1, 0, q, j] * fo[0, a, q, j]
                st[21 + a, j] = uf
                E = (y - e1) * dec
            out[13 + a, j] = E
            al0 = -kk * e1 + vd[a] - hh * E
            if k == 0:
                st[0 + a, j] = al0
                st[3 + a, j] = 0.0
            alpha0[a] = al0
            v1 = e1 - st[6 + a, j]
            e2 = vel[a] - st[0 + a, j]
            ades[a] = -kk * e2 + st[3 + a, j] - v1
            out[6 + a, j] = e1
        # --- thrust-acceleration vector, smooth tilt and thrust saturation
        Ax = (ades[0] - st[30, j]) / rho
        Ay = (ades[1] - st[31, j]) / rho
        Az = (ades[2] - st[32, j] + g) / rho
        Azs = _smooth_max_c(Az, az_min, 0.1 * az_min)
        lim = tan_tilt * Azs
        hm = math.sqrt(Ax * Ax + Ay * Ay)
        q4 = (hm / lim) ** 4
        sc = 1.0 / math.sqrt(math.sqrt(1.0 + q4))
        Axs, Ays = Ax * sc, Ay * sc
        if amax > 0.0:
            mag = math.sqrt(Axs * Axs + Ays * Ays + Azs * Azs)
            q8 = (mag / amax) ** 8
            s2 = 1.0 / math.sqrt(math.sqrt(math.sqrt(1.0 + q8)))
            Axs, Ays, Azs = Axs * s2, Ays * s2, Azs * s2
        sat = (Ax - Axs, Ay - Ays, Az - Azs)
        # --- compensating signals and command filters advance one period
        for a in range(3):
            xi2 = st[9 + a, j]
            st[9 + a, j] = xi2 + T * (-kk * xi2 - rho * sat[a])
            st[6 + a, j] = st[6 + a, j] + T * (-kk * st[6 + a, j] + (st[0 + a, j] - alpha0[a]) + xi2)
            x1, x2 = st[0 + a, j], st[3 + a, j]
            st[0 + a, j] = f11 * x1 + f12 * x2 + b1 * alpha0[a]
            st[3 + a, j] = f21 * x1 + f22 * x2 + b2 * alpha0[a]
            st[27 + a, j] = inp[3 + a, j]
            out[16 + a, j] = st[6 + a, j]
            out[19 + a, j] = st[9 + a, j]
        st[24, j] = sth * cphi * cpsi + sphi * spsi
        st[25, j] = sth * cphi * spsi - sphi * cpsi
        st[26, j] = cth * cphi
        st[17, j] = k + 1.0
        mag = math.sqrt(Axs * Axs + Ays * Ays + Azs * Azs)
        st[33, j] = Azs / mag
        ux, uy = m * Axs, m * Ays
        if yaw_fix:
            # Eq. 15 maps (ux, uy) through the desired yaw; rotate them by (psi_d - psi) so the
            # force comes out right for the measured yaw while the heading still turns.
            dpsi = inp[19, j] - psi
            cd, sd = math.cos(dpsi), math.sin(dpsi)
            ux, uy = cd * ux - sd * uy, sd * ux + cd * uy
        # The roll and pitch that produce this force exactly: Eq. 15 divides by them (not by the
        # measured ones), so it returns u1 = m |A| and the exact attitude, the attitude the
        # vehicle has when the delayed thrust arrives.
        pd_ = inp[19, j]
        spd, cpd = math.sin(pd_), math.cos(pd_)
        sp_ = (ux * spd - uy * cpd) / (m * mag)
        if sp_ > 1.0:
            sp_ = 1.0
        if sp_ < -1.0:
            sp_ = -1.0
        out[24, j] = math.asin(sp_)
        out[25, j] = math.atan2(ux * cpd + uy * spd, m * Azs)
        out[0, j], out[1, j], out[2, j] = ux, uy, m * Azs
        out[3, j], out[4, j], out[5, j] = tau, pz_p, vz_p
        out[9, j], out[10, j], out[11, j] = st[30, j], st[31, j], st[32, j]
        out[12, j] = m / rho
        out[22, j] = contrast
        out[23, j] = 1.0 if (abs(sat[0]) + abs(sat[1]) + abs(sat[2])) > 1e-3 else 0.0


position_step = jit(position_python)


def attitude_python(c, st, W, centers, w2, U, P1, P2, inp, out, S):
    """One attitude step of every run (see the module docstrings)."""
    R = st.shape[1]
    for j in range(R):
        T, kk = c[6, j], c[7, j]
        f11, f12, f21, f22, b1, b2, wn2, zw2 = c[8, j], c[9, j], c[10, j], c[11, j], c[12, j], c[13, j], \
            c[14, j], c[15, j]
        Lo, gw, rw, gi, rlo, rhi = c[16, j], c[17, j], c[18, j], c[19, j], c[20, j], c[21, j]
        nd, nodes, L = int(c[22, j]), int(c[23, j]), int(c[24, j])
        k = int(st[21, j])
        w = (inp[3, j], inp[4, j], inp[5, j])
        gyro = (c[3, j] * w[1] * w[2], c[4, j] * w[0] * w[2], c[5, j] * w[0] * w[1])
        for a in range(3):
            inertia = c[a, j]
            ang, rate, sp = inp[a, j], w[a], inp[6 + a, j]
            rho = st[18 + a, j]
            # --- learning observer of the angular acceleration
            tq = U[(k - 1 - nd) % L, a, j]
            if k > 0:
                acc = rho * tq / inertia + st[22 + a, j] + st[28 + a, j] + Lo * (st[25 + a, j] - st[15 + a, j])
                st[15 + a, j] = st[15 + a, j] + T * acc
            else:
                st[15 + a, j] = rate
            res = rate - st[15 + a, j]
            f = _learn_c(W, S, a, j, rate, res, k > 0, centers, w2, nodes, T * gw, rw)
            st[28 + a, j] = f
            if k > 0:
                rho = rho + T * gi * tq / inertia * res
                if rho < rlo:
                    rho = rlo
                if rho > rhi:
                    rho = rhi
                st[18 + a, j] = rho
            # --- setpoint filter (starts at the measured attitude; the yaw has its own bandwidth)
            if k == 0:
                st[0 + a, j] = ang
                st[3 + a, j] = 0.0
            s1, s2 = st[0 + a, j], st[3 + a, j]
            if a == 2:
                sf11, sf12, sf21, sf22, sb1, sb2 = c[25, j], c[26, j], c[27, j], c[28, j], c[29, j], c[30, j]
                s3 = c[31, j] * (sp - s1) - c[32, j] * s2
            else:
                sf11, sf12, sf21, sf22, sb1, sb2 = f11, f12, f21, f22, b1, b2
                s3 = wn2 * (sp - s1) - zw2 * s2
            # --- prediction over the torques not yet applied
            ang_p, rate_p = ang, rate
            if nd > 0:
                th = nd * T
                t1, tw = _window_c(P1, P2, k, nd, L, j, a)
                a0 = gyro[a] + f
                rate_p = rate + T * (rho * t1 / inertia + nd * a0)
                ang_p = ang + rate * th + T * T * (rho * tw / inertia + a0 * (nd * nd) * 0.5)
                s1 = s1 + s2 * th + 0.5 * s3 * th * th
                s2 = s2 + s3 * th
            e1 = ang_p - s1
            al0 = -kk * e1 + s2
            if k == 0:
                st[6 + a, j] = al0
                st[9 + a, j] = 0.0
            v1 = e1 - st[12 + a, j]
            e2 = rate_p - st[6 + a, j]
            ades = -kk * e2 + st[9 + a, j] - v1
            u = inertia * (ades - gyro[a] - f) / rho
            out[a, j] = u
            out[3 + a, j] = e1
            out[6 + a, j] = f
            out[9 + a, j] = inertia / rho
            # --- advance the compensating signal and the filters one period
            st[12 + a, j] = st[12 + a, j] + T * (-kk * st[12 + a, j] + (st[6 + a, j] - al0))
            x1, x2 = st[6 + a, j], st[9 + a, j]
            st[6 + a, j] = c[33, j] * x1 + c[34, j] * x2 + c[37, j] * al0
            st[9 + a, j] = c[35, j] * x1 + c[36, j] * x2 + c[38, j] * al0
            x1, x2 = st[0 + a, j], st[3 + a, j]
            st[0 + a, j] = sf11 * x1 + sf12 * x2 + sb1 * sp
            st[3 + a, j] = sf21 * x1 + sf22 * x2 + sb2 * sp
            st[22 + a, j] = gyro[a]
            st[25 + a, j] = rate
            _push_c(U, P1, P2, j, a, k, u, L)
        st[21, j] = k + 1.0


attitude_step = jit(attitude_python)
