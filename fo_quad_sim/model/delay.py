"""Per-channel transport delay on the plant inputs u1..u4.

Constant delay: each channel ``i`` delays its input by ``N_i = tau_i / dt`` plant steps
exactly: the value pushed at step ``k`` comes out at step ``k + N_i``.  A delay that is not an
integer multiple of the plant step is rejected (no interpolation), so the delay a user asks
for is the delay the plant applies.  Before the first ``N_i`` steps the queue returns its
initial history: hover thrust ``m g`` on u1 and zero torques on u2..u4 by default, i.e. the
vehicle was hovering before the run began.

Time-varying delay (:func:`transport_lags`): the command sent at step ``j`` travels for
``d_j`` steps (a schedule of delays plus a seeded jitter per step) through a first-in,
first-out link: it arrives at ``a_j = max(a_{j-1}, j + d_j)``, never before one sent earlier,
so the order of commands is kept.  Step ``k`` applies the newest command that has arrived.
When the delay grows, nothing new arrives for a while and the last command is held; when it
shrinks, several commands arrive at once and only the newest is applied (the ones in
between are superseded, never applied late).  A constant ``d_j = N`` gives the constant line
exactly.

Every step costs O(1) per channel (a ring buffer), whatever the delay.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np

__all__ = ["DelayLine", "delay_steps", "transport_lags", "JITTER_STREAM"]

#: Second word of the jitter generator's seed (``SeedSequence([seed, JITTER_STREAM])``), so
#: the jitter of a scenario never shares numbers with its gusts (seeded ``seed + i``).
JITTER_STREAM = 0x6A177E2

_TOL = 1e-9


def delay_steps(tau: float, dt: float, *, name: str = "tau") -> int:
    """Return ``tau / dt`` as an integer number of steps, or raise ValueError.

    Raises
    ------
    ValueError
        If ``tau`` is negative or not finite, or not an integer multiple of ``dt``.
    """
    if not (tau == tau) or tau in (float("inf"), float("-inf")):
        raise ValueError(f"{name} must be finite, got {tau!r}")
    if tau < 0:
        raise ValueError(f"{name} must be >= 0 s, got {tau!r}")
    ratio = tau / dt
    if not ratio < 1e15:
        raise ValueError(f"{name} = {tau!r} s is too long for the plant step dt = {dt!r} s "
                         f"({name}/dt = {ratio:.3g} steps)")
    n = round(ratio)
    if abs(ratio - n) > _TOL * max(1.0, ratio):
        raise ValueError(
            f"{name} = {tau!r} s is not an integer multiple of the plant step dt = {dt!r} s "
            f"({name}/dt = {ratio:.6g}); choose {name} = k*dt")
    return int(n)


def transport_lags(n: int, dt: float, tau: float, schedule: Sequence[Sequence[float]] = (),
                   jitter: float = 0.0, seed: int = 0) -> Optional[np.ndarray]:
    """Per step ``k < n``, how many steps old the applied command is: ``k - j`` for the newest
    command ``j`` that has arrived, ``k + 1`` while none has (the line's initial history).

    The command sent at step ``j`` travels ``d_j`` steps: ``tau``, or from time ``t_s`` on the
    ``tau_s`` of each ``(t_s, tau_s)`` of ``schedule`` (starting at the first step at or after
    ``t_s``), plus a jitter drawn uniformly from ``{0, 1, ..., jitter / dt}`` steps per command
    from ``numpy.random.default_rng([seed, JITTER_STREAM])``.  Commands keep their order (see
    the module docstring).  Returns None when the delay is constant (no schedule, no jitter):
    the fixed line needs no table.

    Raises
    ------
    ValueError
        A delay or the jitter that is not a whole number of steps, or a schedule whose times
        are not increasing.
    """
    if not schedule and jitter == 0:
        return None
    base = np.full(n, delay_steps(tau, dt), dtype=np.int64)
    last = -math.inf
    for i, entry in enumerate(schedule):
        t_s, tau_s = float(entry[0]), float(entry[1])
        if not (math.isfinite(t_s) and t_s >= 0 and t_s > last):
            raise ValueError(f"tau_schedule[{i}]: times must be finite, >= 0 and increasing, got {t_s!r}")
        last = t_s
        start = int(math.ceil(t_s / dt - _TOL * max(1.0, t_s / dt)))
        base[start:] = delay_steps(tau_s, dt, name=f"tau_schedule[{i}] delay")
    j_max = delay_steps(jitter, dt, name="jitter")
    if j_max:
        rng = np.random.default_rng([int(seed), JITTER_STREAM])
        base += rng.integers(0, j_max + 1, size=n)
    sent = np.arange(n, dtype=np.int64)
    arrival = np.maximum.accumulate(sent + base)
    newest = np.searchsorted(arrival, sent, side="right") - 1   # -1: nothing arrived yet
    return sent - newest


class DelayLine:
    """Transport-delay queue on the four input channels.

    Parameters
    ----------
    taus : sequence of 4 floats
        Delay of each channel u1..u4 [s]; 0 means no delay.
    dt : float
        Plant step [s]; each ``tau_i`` must be a multiple of it.
    initial : sequence of 4 floats
        History returned before the queue has filled (default: zeros; the runner
        passes hover thrust for u1).
    lags : sequence of 4 (array or None), optional
        A time-varying delay per channel: the table of :func:`transport_lags` (steps between
        the applied command and the current step), which replaces that channel's ``tau``.
        Past the table's end the channel keeps its last lag.
    """

    def __init__(self, taus: Sequence[float], dt: float, initial: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
                 lags: Optional[Sequence[Optional[np.ndarray]]] = None):
        if len(taus) != 4 or len(initial) != 4 or (lags is not None and len(lags) != 4):
            raise ValueError("DelayLine needs four delays and four initial values (u1..u4)")
        self.dt = float(dt)
        self.steps = [delay_steps(t, dt, name=f"tau{i + 1}") for i, t in enumerate(taus)]
        self.initial = [float(v) for v in initial]
        self.lags = [None if lags is None or lags[i] is None else [int(v) for v in lags[i]] for i in range(4)]
        self.reset()

    def reset(self) -> None:
        """Refill every channel with its initial history."""
        self._buf = [[self.initial[i]] * n for i, n in enumerate(self.steps)]
        self._idx = [0, 0, 0, 0]
        self._k = 0
        # Time-varying channels: slot j % size holds the command of step j (initial before).
        self._ring = [None if lag is None else [self.initial[i]] * (max(lag) + 1) for i, lag in enumerate(self.lags)]

    def step(self, u: Sequence[float]) -> list:
        """Push the commands of this step and return the delayed ones."""
        out = []
        k = self._k
        for i in range(4):
            lag = self.lags[i]
            if lag is not None:
                ring = self._ring[i]
                size = len(ring)
                ring[k % size] = u[i]
                out.append(ring[(k - lag[min(k, len(lag) - 1)]) % size])
                continue
            n = self.steps[i]
            if n == 0:
                out.append(u[i])
                continue
            buf = self._buf[i]
            j = self._idx[i]
            out.append(buf[j])
            buf[j] = u[i]
            self._idx[i] = j + 1 if j + 1 < n else 0
        self._k = k + 1
        return out
