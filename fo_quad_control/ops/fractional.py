r"""Fractional-order operators :math:`D^\beta`, :math:`-1 < \beta < 1`.

Two realizations:

* :class:`Oustaloup` -- the recursive Oustaloup approximation of :math:`s^\beta` over a
  band :math:`[\omega_b, \omega_h]` with :math:`2N+1` real pole/zero pairs, written in
  parallel (partial-fraction) form and discretized by the bilinear (Tustin) transform at
  the controller period.  Negative orders use the floor rule
  :math:`s^\beta = s^{-1} s^{\beta + 1}` (a true integrator times a fractional
  derivative).  This is the operator the controllers use.
* :class:`GrunwaldLetnikov` -- the Grünwald-Letnikov sum with a finite memory, an
  independent check of the first.

Both start at rest (zero history), so feeding them ``z`` gives the Riemann-Liouville
operator and feeding ``z - z(0)`` the Caputo operator.  ``beta == 0`` is the identity
exactly (no filter at all).

Oustaloup design (continuous), for :math:`0 < |\alpha| < 1`:

.. math::

    G(s) = \omega_h^\alpha \prod_{k=-N}^{N} \frac{s + \omega'_k}{s + \omega_k},\quad
    \omega'_k = \omega_b \rho^{(k + N + (1-\alpha)/2)/(2N+1)},\quad
    \omega_k = \omega_b \rho^{(k + N + (1+\alpha)/2)/(2N+1)},\quad
    \rho = \omega_h / \omega_b .

Each mode :math:`r_k/(s + p_k)` of the partial-fraction expansion is discretized
exactly as Tustin maps it, so the whole discrete filter equals the Tustin transform
of :math:`G` while every state stays a decoupled first-order recursion (well
conditioned, and vectorizable across channels and runs).
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Union

import numpy as np

__all__ = ["oustaloup_zpk", "oustaloup_modes", "Oustaloup", "GrunwaldLetnikov"]

ArrayLike = Union[float, Sequence[float], np.ndarray]


def _check_beta(beta: float) -> None:
    if not (isinstance(beta, (int, float, np.floating)) and -1.0 < float(beta) < 1.0):
        raise ValueError(f"fractional order beta must lie in (-1, 1), got {beta!r}")


def oustaloup_zpk(alpha: float, n: int = 5, wb: float = 1e-3, wh: float = 1e3):
    r"""Zeros, poles (as positive corner frequencies) and gain of Oustaloup's :math:`s^\alpha`.

    Returns ``(zeros, poles, gain)`` with ``G(s) = gain * prod(s + zeros) / prod(s + poles)``.
    """
    if not (0.0 < abs(alpha) < 1.0):
        raise ValueError(f"Oustaloup order must satisfy 0 < |alpha| < 1, got {alpha!r}")
    if n < 1 or not (0 < wb < wh):
        raise ValueError(f"need N >= 1 and 0 < wb < wh, got N={n}, wb={wb}, wh={wh}")
    k = np.arange(-n, n + 1)
    rho = wh / wb
    m = 2 * n + 1
    zeros = wb * rho ** ((k + n + 0.5 * (1 - alpha)) / m)
    poles = wb * rho ** ((k + n + 0.5 * (1 + alpha)) / m)
    return zeros, poles, wh ** alpha


def oustaloup_modes(beta: float, n: int = 5, wb: float = 1e-3, wh: float = 1e3):
    """Partial-fraction form of the continuous operator for order ``beta``.

    Returns ``(direct, residues, poles)`` with
    ``H(s) = direct + sum(residues / (s + poles))``; a pole at 0 is the floor-rule
    integrator of a negative order.
    """
    _check_beta(beta)
    if beta == 0:
        return 1.0, np.zeros(0), np.zeros(0)
    alpha = beta + 1.0 if beta < 0 else beta
    zeros, poles, gain = oustaloup_zpk(alpha, n, wb, wh)
    res = np.empty(poles.size)
    for i, p in enumerate(poles):
        others = np.delete(poles, i)
        res[i] = gain * np.prod(zeros - p) / np.prod(others - p)
    if beta > 0:
        return gain, res, poles
    # s^beta = G(s)/s: residue at 0 is G(0); at -p_k the residue of G divided by -p_k.
    g0 = gain * np.prod(zeros / poles)
    return 0.0, np.concatenate(([g0], res / (-poles))), np.concatenate(([0.0], poles))


class Oustaloup:
    r"""Discrete Oustaloup operator :math:`D^\beta` for one or several channels.

    Parameters
    ----------
    beta : float or sequence
        Order per channel, each in (-1, 1); a scalar applies to every channel.
    dt : float
        Sample period [s] (the controller period).
    channels : int
        Number of independent channels filtered in parallel.
    n : int
        Oustaloup order N (2N+1 pole/zero pairs); default 5.
    wb, wh : float
        Fitting band [rad/s]; default [1e-3, 1e3].

    Notes
    -----
    ``step(u)`` takes the input sample ``u[k]`` and returns ``y[k]``, which depends on
    ``u[k]`` directly (the filter has feed-through).  A channel with ``beta == 0``
    returns its input unchanged, bit for bit.
    """

    def __init__(self, beta: ArrayLike, dt: float, channels: int = 1, n: int = 5,
                 wb: float = 1e-3, wh: float = 1e3, batch: Optional[int] = None):
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be a positive finite number, got {dt!r}")
        shape = (channels,) if batch is None else (channels, int(batch))
        b = np.asarray(beta, dtype=float)
        if batch is not None and b.ndim == 1 and b.shape[0] == channels:
            b = b[:, None]
        betas = np.broadcast_to(b, shape).copy()
        self.beta = betas
        self.shape = shape
        self.dt = float(dt)
        self.n, self.wb, self.wh = n, wb, wh
        cache: dict = {}
        modes = {}
        for idx in np.ndindex(*shape):
            bv = float(betas[idx])
            if bv not in cache:
                cache[bv] = oustaloup_modes(bv, n, wb, wh)
            modes[idx] = cache[bv]
        width = max(len(m[1]) for m in modes.values())
        self.direct = np.zeros(shape)
        self.res = np.zeros(shape + (width,))
        self.a = np.zeros(shape + (width,))
        self.g = np.zeros(shape + (width,))
        half = 0.5 * self.dt
        for idx, (d, r, p) in modes.items():
            k = len(r)
            self.direct[idx] = d
            self.res[idx][:k] = r
            self.a[idx][:k] = (1.0 - p * half) / (1.0 + p * half)
            self.g[idx][:k] = half / (1.0 + p * half)
        self.channels = channels
        self.reset()

    def reset(self) -> None:
        """Return to rest: zero mode states and zero previous input."""
        self.w = np.zeros_like(self.a)
        self.u_prev = np.zeros(self.shape)

    def step(self, u: ArrayLike) -> np.ndarray:
        """Filter one sample per channel (and per run with ``batch``); returns shape ``(channels[, batch])``.

        Modes are summed in index order along the last axis, the same order for one run
        or many, so batched and single-run outputs agree bit for bit.
        """
        u = np.asarray(u, dtype=float).reshape(self.shape)
        self.w = self.a * self.w + self.g * (u + self.u_prev)[..., None]
        self.u_prev = u
        return self.direct * u + (self.res * self.w).sum(axis=-1)

    def frequency_response(self, omega: np.ndarray) -> np.ndarray:
        """Discrete frequency response at ``z = exp(j omega dt)``, shape ``(channels, len(omega))``."""
        z = np.exp(1j * np.asarray(omega) * self.dt)
        zi = 1.0 / z
        if len(self.shape) != 1:
            raise ValueError("frequency_response is defined for an operator without batch")
        h = np.repeat(self.direct[:, None].astype(complex), len(z), axis=1)
        for c in range(self.channels):
            for r, a, g in zip(self.res[c], self.a[c], self.g[c]):
                if r != 0.0:
                    h[c] += r * g * (1 + zi) / (1 - a * zi)
        return h

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """Filter a whole single-channel sequence from rest (resets the state)."""
        self.reset()
        return np.array([self.step(v)[0] for v in np.asarray(u, dtype=float)])


class GrunwaldLetnikov:
    r"""Grünwald-Letnikov operator :math:`D^\beta` with memory length ``memory`` samples.

    ``y[k] = dt^{-beta} * sum_{j=0}^{min(k, L)} c_j u[k-j]`` with
    ``c_0 = 1, c_j = c_{j-1} (1 - (beta + 1)/j)``; at rest before ``k = 0`` (Riemann-Liouville).
    """

    def __init__(self, beta: float, dt: float, memory: int = 100_000):
        _check_beta(beta)
        if not (dt > 0) or memory < 1:
            raise ValueError("GrunwaldLetnikov needs dt > 0 and memory >= 1")
        self.beta, self.dt, self.memory = float(beta), float(dt), int(memory)
        c = np.empty(self.memory + 1)
        c[0] = 1.0
        for j in range(1, self.memory + 1):
            c[j] = c[j - 1] * (1.0 - (self.beta + 1.0) / j)
        self.coeffs = c
        self.scale = self.dt ** (-self.beta)

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """Apply the operator to a whole sequence (vectorized short-memory convolution)."""
        u = np.asarray(u, dtype=float)
        if self.beta == 0.0:
            return u.copy()
        full = np.convolve(u, self.coeffs[: min(len(u), self.memory + 1)])[: len(u)]
        return self.scale * full
