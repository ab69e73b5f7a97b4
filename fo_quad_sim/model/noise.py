"""Seeded measurement noise on the state the controllers observe.

A scenario's ``noise`` gives a standard deviation per state channel
(:data:`~fo_quad_sim.model.scenario.STATE_CHANNELS`).  At each control step one vector of
12 standard normals is drawn from ``numpy.random.default_rng([seed, NOISE_STREAM])`` (all
12, whatever the channels set, so the stream does not depend on them) and
``x_i + sigma_i z_i`` is what the controllers see; the plant and the metrics keep the true
state.  :class:`NoiseBlocks` draws the same numbers for many runs in blocks of control steps
(a generator's normals do not depend on how many are drawn at a time), so a batch of runs
observes bit-identically to each run alone.
"""

from __future__ import annotations

from typing import List, Optional, Sequence

import numpy as np

from fo_quad_sim.model.scenario import NOISE_STREAM, Scenario

__all__ = ["MeasurementNoise", "NoiseBlocks"]


def _generator(sc: Scenario) -> np.random.Generator:
    return np.random.default_rng([int(sc.seed), NOISE_STREAM])


class MeasurementNoise:
    """One run's noise: :meth:`observe` returns the state plus this control step's noise."""

    def __init__(self, sc: Scenario):
        sigma = sc.noise_sigma()
        if sigma is None:
            raise ValueError("the scenario has no measurement noise")
        self.sigma = sigma
        self._rng = _generator(sc)

    def observe(self, x: Sequence[float]) -> List[float]:
        """``x`` with the next control step's noise added (12 floats)."""
        z = self._rng.standard_normal(12)
        s = self.sigma
        return [x[i] + s[i] * float(z[i]) for i in range(12)]


class NoiseBlocks:
    """The noise of the runs of ``scenarios`` that have any, ``block`` control steps at a time.

    ``cols`` are the indices of the noisy runs; :meth:`observe` adds their noise to the columns
    of a ``(12, runs)`` state array (the others are left untouched, bit for bit).
    """

    def __init__(self, scenarios: Sequence[Scenario], block: int = 256):
        sig = [sc.noise_sigma() for sc in scenarios]
        self.cols = np.array([r for r, s in enumerate(sig) if s is not None], dtype=np.int64)
        self.sigma = np.array([sig[r] for r in self.cols], dtype=float).T.reshape(12, len(self.cols))
        self._rngs = [_generator(scenarios[r]) for r in self.cols]
        self.block = int(block)
        self._z: Optional[np.ndarray] = None
        self._c = 0

    def __bool__(self) -> bool:
        return bool(len(self.cols))

    def observe(self, x: np.ndarray) -> np.ndarray:
        """A copy of ``x`` with the next control step's noise on the noisy runs' columns."""
        i = self._c % self.block
        if i == 0:
            self._z = np.stack([g.standard_normal((self.block, 12)) for g in self._rngs], axis=2)
        self._c += 1
        out = x.copy()
        out[:, self.cols] = x[:, self.cols] + self.sigma * self._z[i]
        return out
