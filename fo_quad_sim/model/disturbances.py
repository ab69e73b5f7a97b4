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

from fo_quad_msgs.params import MAX_SEED

__all__ = ["Constant", "Step", "Sinusoid", "Gust", "DisturbanceSet", "DisturbanceTable", "make_disturbance",
           "KINDS"]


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
        if isinstance(self.rms, bool) or not isinstance(self.rms, (int, float)) or not 0 <= self.rms < math.inf:
            raise ValueError(f"gust rms must be a finite number >= 0, got {self.rms!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"gust seed must be a whole number in 0..{MAX_SEED}, got {self.seed!r}")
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

    def __init__(self, items: Sequence = ()):
        self.items: List = list(items)
        self._const = [0.0] * 6
        self._varying = []
        for it in self.items:
            if isinstance(it, Constant):
                self._const[it.channel - 1] += it.value
            else:
                self._varying.append(it)

    @property
    def constant(self) -> list:
        """d1..d6 of the constant disturbances alone (all of d(t) when nothing varies)."""
        return list(self._const)

    @property
    def varies(self) -> bool:
        """Whether any disturbance depends on time."""
        return bool(self._varying)

    def __call__(self, t: float) -> list:
        """d1..d6 at time ``t`` [s]: the sum of every disturbance on each channel."""
        d = list(self._const)
        for it in self._varying:
            d[it.channel - 1] += it(t)
        return d


# ---------------------------------------------------------------------------
# Many runs at once (the batched runner): every time-varying disturbance of every run in flat
# arrays, evaluated by one compiled loop with the same operations, in the same order, as the
# objects above (``test_batch`` checks the bits).

_STEP, _SINE, _GUST = 1, 2, 3


def _evaluate_python(t, const, kind, run, chan, par, first, count, freqs, phases, out):
    """``out`` (6, runs) = d1..d6 of every run at ``t``: each run's constants, then each varying
    disturbance added in the order its run lists them.
    """
    two_pi = 2 * math.pi
    for i in range(const.shape[0]):
        for r in range(const.shape[1]):
            out[i, r] = const[i, r]
    for j in range(kind.shape[0]):
        k = kind[j]
        if k == _STEP:
            v = par[j, 0] if par[j, 1] <= t < par[j, 2] else 0.0
        elif k == _SINE:
            v = par[j, 0] * math.sin(two_pi * par[j, 1] * t + par[j, 2]) + par[j, 3]
        else:
            acc = 0.0
            for q in range(first[j], first[j] + count[j]):
                acc += math.sin(two_pi * freqs[q] * t + phases[q])
            v = par[j, 0] * acc
        out[chan[j], run[j]] += v


from fo_quad_control.ops.jit import jit  # noqa: E402  (after the plain-Python definition it compiles)

_evaluate = jit(_evaluate_python)


class DisturbanceTable:
    """The disturbances of many runs (one :class:`DisturbanceSet` each), for the batched runner.

    ``table(t, out)`` fills ``out`` (6, runs) with what each set's ``__call__`` returns at ``t``,
    bit for bit.
    """

    def __init__(self, sets: Sequence[DisturbanceSet]):
        self.const = np.array([s.constant for s in sets], dtype=float).T.copy()
        rows, freqs, phases = [], [], []
        for r, s in enumerate(sets):
            for it in s._varying:
                if isinstance(it, Step):
                    rows.append((_STEP, r, it.channel - 1, (it.value, it.t0, it.t1, 0.0), 0, 0))
                elif isinstance(it, Sinusoid):
                    rows.append((_SINE, r, it.channel - 1, (it.amplitude, it.freq, it.phase, it.offset), 0, 0))
                elif isinstance(it, Gust):
                    amp = it.rms * math.sqrt(2.0 / it.n)
                    rows.append((_GUST, r, it.channel - 1, (amp, 0.0, 0.0, 0.0), len(freqs), it.n))
                    freqs += [float(f) for f in it._freqs]
                    phases += [float(p) for p in it._phases]
                else:  # pragma: no cover - every kind is listed above
                    raise TypeError(f"no batched form of {type(it).__name__}")
        self.varies = bool(rows)
        self.kind = np.array([r[0] for r in rows], dtype=np.int64)
        self.run = np.array([r[1] for r in rows], dtype=np.int64)
        self.chan = np.array([r[2] for r in rows], dtype=np.int64)
        self.par = np.array([r[3] for r in rows], dtype=float).reshape(len(rows), 4)
        self.first = np.array([r[4] for r in rows], dtype=np.int64)
        self.count = np.array([r[5] for r in rows], dtype=np.int64)
        self.freqs = np.array(freqs, dtype=float)
        self.phases = np.array(phases, dtype=float)

    def __call__(self, t: float, out: np.ndarray) -> None:
        """Fill ``out`` (6, runs) with d1..d6 of every run at time ``t`` [s]."""
        _evaluate(float(t), self.const, self.kind, self.run, self.chan, self.par, self.first, self.count,
                  self.freqs, self.phases, out)
