"""Per-channel transport delay on the plant inputs u1..u4.

Each channel ``i`` delays its input by ``N_i = tau_i / dt`` plant steps exactly: the
value pushed at step ``k`` comes out at step ``k + N_i``.  A delay that is not an
integer multiple of the plant step is rejected (no interpolation), so the delay a
user asks for is the delay the plant applies.  Before the first ``N_i`` steps the
queue returns its initial history: hover thrust ``m g`` on u1 and zero torques on
u2..u4 by default, i.e. the vehicle was hovering before the run began.

Every step costs O(1) per channel (a ring buffer), whatever the delay.
"""

from __future__ import annotations

from typing import Sequence

__all__ = ["DelayLine", "delay_steps"]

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
    """

    def __init__(self, taus: Sequence[float], dt: float, initial: Sequence[float] = (0.0, 0.0, 0.0, 0.0)):
        if len(taus) != 4 or len(initial) != 4:
            raise ValueError("DelayLine needs four delays and four initial values (u1..u4)")
        self.dt = float(dt)
        self.steps = [delay_steps(t, dt, name=f"tau{i + 1}") for i, t in enumerate(taus)]
        self.initial = [float(v) for v in initial]
        self.reset()

    def reset(self) -> None:
        """Refill every channel with its initial history."""
        self._buf = [[self.initial[i]] * n for i, n in enumerate(self.steps)]
        self._idx = [0, 0, 0, 0]

    def step(self, u: Sequence[float]) -> list:
        """Push the commands of this step and return the delayed ones."""
        out = []
        for i in range(4):
            n = self.steps[i]
            if n == 0:
                out.append(u[i])
                continue
            buf = self._buf[i]
            j = self._idx[i]
            out.append(buf[j])
            buf[j] = u[i]
            self._idx[i] = j + 1 if j + 1 < n else 0
        return out
