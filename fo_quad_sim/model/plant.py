"""The simulated vehicle as one object: state, delay line, disturbances, RK4 steps.

Both the in-process runner and the plant node step this same object, so the two
produce the same trajectory.  Time is kept as an integer step count; the time of
step ``k`` is ``k * dt_ns / 1e9`` seconds (:func:`dt_ns`), the value every node
derives from a message stamp.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

from fo_quad_control.params import NOMINAL, QuadParams
from fo_quad_sim.model.delay import DelayLine, transport_lags
from fo_quad_sim.model.disturbances import DisturbanceSet, make_disturbance
from fo_quad_sim.model.dynamics import rk4_step
from fo_quad_sim.model.scenario import Scenario

__all__ = ["Plant", "RATE_BOUND", "dt_ns", "seeded_disturbances", "plant_params", "disturbance_set", "plant_lags"]


def dt_ns(dt: float) -> int:
    """A step in integer nanoseconds (the scenario guarantees it is whole)."""
    return int(round(dt * 1e9))


#: An angular rate beyond this [rad/s] on any axis ends the run as diverged.  The position bound
#: alone misses a vehicle spinning up under runaway torques (its position stays near the start
#: while its rates grow without limit); no flight of a quadrotor comes within orders of it.
RATE_BOUND = 1e3


def seeded_disturbances(disturbances, seed: int) -> list:
    """The scenario's disturbances with the scenario's ``seed`` filled in: a gust without a
    ``seed`` of its own gets ``seed + i``, ``i`` its place in the list (so two unseeded gusts
    differ, and changing the scenario's seed changes every unseeded gust).
    """
    return [dict(d, seed=int(seed) + i) if d.get("kind") == "gust" and "seed" not in d else dict(d)
            for i, d in enumerate(disturbances)]


def plant_params(sc: Scenario) -> QuadParams:
    """The vehicle's parameters: Table 1 with the scenario's ``plant`` overrides (mismatch)."""
    return NOMINAL.with_mismatch(**sc.plant) if sc.plant else NOMINAL


def disturbance_set(sc: Scenario) -> DisturbanceSet:
    """d1..d6 of the scenario: the payload (``d3 = payload``), then its disturbances in order."""
    return DisturbanceSet([make_disturbance({"kind": "constant", "channel": 3, "value": sc.payload})]
                          + [make_disturbance(d) for d in seeded_disturbances(sc.disturbances, sc.seed)])


def plant_lags(sc: Scenario):
    """The per-step lag table of the scenario's delayed channels (None for a constant delay)."""
    return transport_lags(int(round(sc.duration / sc.dt)) + 1, sc.dt, sc.tau, sc.tau_schedule, sc.jitter, sc.seed)


class Plant:
    """Vehicle of a scenario: ``step(u)`` advances one plant step with command ``u``.

    Attributes
    ----------
    x : list of 12 floats
        State at step ``k``.
    k : int
        Plant steps taken.
    failure : str or None
        Why the run diverged (non-finite state, position beyond the bound, an angular rate
        beyond :data:`RATE_BOUND`), else None.
    """

    def __init__(self, sc: Scenario):
        self.sc = sc
        self.params: QuadParams = plant_params(sc)
        self.dist = disturbance_set(sc)
        taus = [sc.tau if (i + 1) in sc.delay_channels else 0.0 for i in range(4)]
        lags = plant_lags(sc)
        self.delay = DelayLine(taus, sc.dt, initial=(self.params.m * self.params.g, 0.0, 0.0, 0.0),
                               lags=None if lags is None else [lags if (i + 1) in sc.delay_channels else None
                                                               for i in range(4)])
        self.dt = sc.dt
        self.dt_ns = dt_ns(sc.dt)
        self.reset()

    def reset(self) -> None:
        """Back to the scenario's initial state and an initial delay history."""
        self.x = list(self.sc.initial_state())
        self.k = 0
        self.failure: Optional[str] = None
        self.delay.reset()
        self.last_applied = [0.0, 0.0, 0.0, 0.0]

    @property
    def ns(self) -> int:
        """Time of the current step [ns]."""
        return self.k * self.dt_ns

    @property
    def t(self) -> float:
        """Time of the current step [s]."""
        return self.ns / 1e9

    def step(self, u: Sequence[float]) -> bool:
        """Advance one plant step with command ``u`` (delayed by the queue); False if diverged."""
        applied = self.delay.step(u)
        self.last_applied = applied
        try:
            self.x = rk4_step(self.x, applied, self.dist(self.t), self.params, self.dt)
        except (ValueError, OverflowError):  # math.sin(inf) inside an RK4 stage
            self.x = [math.nan] * 12
        self.k += 1
        x = self.x
        if not all(math.isfinite(v) for v in x):
            self.failure = f"non-finite state at t={self.t:.6g} s"
            return False
        b = self.sc.divergence_bound
        if abs(x[0]) > b or abs(x[2]) > b or abs(x[4]) > b:
            self.failure = f"position beyond {b} m at t={self.t:.6g} s"
            return False
        if abs(x[7]) > RATE_BOUND or abs(x[9]) > RATE_BOUND or abs(x[11]) > RATE_BOUND:
            self.failure = f"angular rate beyond {RATE_BOUND:g} rad/s at t={self.t:.6g} s"
            return False
        return True
