"""Disturbance accelerations d1..d6 of Eq. 11.

Every disturbance is a pure function of time acting on one channel (1..6), so a run
is reproducible and the in-process runner and the plant node agree exactly.  The
paper's "payload" is the constant ``d3 = +payload`` (Figure 3 caption).  The plant
holds ``d`` constant over each integration step (evaluated at the step's start).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Sequence

import numpy as np

__all__ = ["Constant", "Step", "Sinusoid", "Gust", "DisturbanceSet", "make_disturbance", "KINDS"]


#: Sinusoids a gust may sum (each costs a sine per plant step).
MAX_GUST_SINES = 1000


def _check_channel(channel: int) -> None:
    if isinstance(channel, bool) or not isinstance(channel, int) or channel not in (1, 2, 3, 4, 5, 6):
        raise ValueError(f"disturbance channel must be 1..6 (d1..d6), got {channel!r}")


@dataclass(frozen=True)
class Constant:
    """``d_channel = value`` for all t."""

    channel: int
    value: float

    def __post_init__(self) -> None:
        _check_channel(self.channel)

    def __call__(self, t: float) -> float:
        """The disturbance at time ``t`` [s]."""
        return self.value


@dataclass(frozen=True)
class Step:
    """``d_channel = value`` for ``t >= t0``, 0 before (and after ``t1`` when given)."""

    channel: int
    value: float
    t0: float = 0.0
    t1: float = math.inf

    def __post_init__(self) -> None:
        _check_channel(self.channel)

    def __call__(self, t: float) -> float:
        """The disturbance at time ``t`` [s]."""
        return self.value if self.t0 <= t < self.t1 else 0.0


@dataclass(frozen=True)
class Sinusoid:
    """``d_channel = amplitude sin(2 pi freq t + phase) + offset``."""

    channel: int
    amplitude: float
    freq: float
    phase: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        _check_channel(self.channel)

    def __call__(self, t: float) -> float:
        """The disturbance at time ``t`` [s]."""
        return self.amplitude * math.sin(2 * math.pi * self.freq * t + self.phase) + self.offset


@dataclass(frozen=True)
class Gust:
    """Seeded random gust: a sum of ``n`` sinusoids with random frequencies in
    ``[f_lo, f_hi]`` Hz and random phases, scaled so its RMS is ``rms``.

    A pure function of time: the same seed gives the same gust in every process.
    """

    channel: int
    rms: float
    seed: int = 0
    f_lo: float = 0.05
    f_hi: float = 2.0
    n: int = 8
    _freqs: tuple = field(init=False, repr=False, compare=False)
    _phases: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        _check_channel(self.channel)
        if isinstance(self.n, bool) or not isinstance(self.n, int) or not 1 <= self.n <= MAX_GUST_SINES:
            raise ValueError(f"gust n (sinusoids) must be a whole number in 1..{MAX_GUST_SINES}, got {self.n!r}")
        if not (0 < self.f_lo <= self.f_hi):
            raise ValueError("gust needs 0 < f_lo <= f_hi")
        rng = np.random.default_rng(self.seed)
        object.__setattr__(self, "_freqs", tuple(rng.uniform(self.f_lo, self.f_hi, self.n)))
        object.__setattr__(self, "_phases", tuple(rng.uniform(0, 2 * math.pi, self.n)))

    def __call__(self, t: float) -> float:
        """The disturbance at time ``t`` [s]."""
        amp = self.rms * math.sqrt(2.0 / self.n)
        return amp * sum(math.sin(2 * math.pi * f * t + ph) for f, ph in zip(self._freqs, self._phases))


KINDS = {"constant": Constant, "step": Step, "sine": Sinusoid, "gust": Gust}


def make_disturbance(spec: dict):
    """Build one disturbance from a dict such as ``{"kind": "step", "channel": 3, "value": 2}``."""
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in KINDS:
        raise ValueError(f"disturbance kind must be one of {sorted(KINDS)}, got {kind!r}")
    try:
        return KINDS[kind](**spec)
    except TypeError as exc:
        raise ValueError(f"bad fields for disturbance of kind {kind!r}: {exc}") from None


class DisturbanceSet:
    """The sum of several disturbances, evaluated as the 6-vector d(t)."""

    def __init__(self, items: Sequence = ()):  # noqa: D107
        self.items: List = list(items)
        self._const = [0.0] * 6
        self._varying = []
        for it in self.items:
            if isinstance(it, Constant):
                self._const[it.channel - 1] += it.value
            else:
                self._varying.append(it)

    def __call__(self, t: float) -> list:
        """d1..d6 at time ``t`` [s]: the sum of every disturbance on each channel."""
        d = list(self._const)
        for it in self._varying:
            d[it.channel - 1] += it(t)
        return d
