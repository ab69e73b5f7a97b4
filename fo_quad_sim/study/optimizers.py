"""The optimizers of ``fo-quad tune``, on the unit cube: ``objective(U) -> costs`` takes a whole
generation.  Each state after a generation is complete (its random generator included), so a
search resumed from a checkpoint goes on exactly where it was.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, Optional

import numpy as np

from fo_quad_msgs.errors import ConfigError

__all__ = ["pso", "de", "STATE_KEYS"]


def pso(objective: Callable[[np.ndarray], np.ndarray], dim: int, *, population: int = 32, generations: int = 20,
        seed: int = 0, state: Optional[dict] = None, on_generation: Optional[Callable[[dict], None]] = None,
        w: float = 0.72, c1: float = 1.49, c2: float = 1.49) -> dict:
    """Particle swarm (global best, inertia ``w``, clamped to the unit cube).

    Parameters
    ----------
    objective : callable
        Costs of a population: ``objective(x)`` with ``x`` of shape (population, dim) in the
        unit cube, one cost each.
    dim : int
        Number of tuned parameters.
    population, generations : int
        Particles, and generations to run.
    seed : int
        The random generator's seed.
    state : dict, optional
        A checkpoint: the search resumes exactly where it was taken.
    on_generation : callable, optional
        ``on_generation(state)`` after each generation.
    w, c1, c2 : float
        Inertia, and the pulls towards each particle's best and the swarm's.

    Returns
    -------
    dict
        The final state ``{"generation", "x", "v", "best_x", "best_cost", "g_x", "g_cost",
        "rng"}``.
    """
    if state is None:
        rng = np.random.default_rng(seed)
        x = rng.random((population, dim))
        v = (rng.random((population, dim)) - 0.5) * 0.2
        cost = np.asarray(objective(x), dtype=float)
        st = {"generation": 0, "x": x, "v": v, "best_x": x.copy(), "best_cost": cost.copy()}
        g = int(np.argmin(cost))
        st.update(g_x=x[g].copy(), g_cost=float(cost[g]), rng=rng.bit_generator.state)
        if on_generation:
            on_generation(st)
    else:
        st = {k: (np.array(v) if k in ("x", "v", "best_x", "best_cost", "g_x") else v) for k, v in state.items()}
    rng = np.random.default_rng()
    rng.bit_generator.state = st["rng"]
    while st["generation"] < generations:
        r1, r2 = rng.random(st["x"].shape), rng.random(st["x"].shape)
        st["v"] = w * st["v"] + c1 * r1 * (st["best_x"] - st["x"]) + c2 * r2 * (st["g_x"] - st["x"])
        st["x"] = np.clip(st["x"] + st["v"], 0.0, 1.0)
        cost = np.asarray(objective(st["x"]), dtype=float)
        better = cost < st["best_cost"]
        st["best_x"][better], st["best_cost"][better] = st["x"][better], cost[better]
        g = int(np.argmin(st["best_cost"]))
        if st["best_cost"][g] < st["g_cost"]:
            st["g_x"], st["g_cost"] = st["best_x"][g].copy(), float(st["best_cost"][g])
        st["generation"] += 1
        st["rng"] = rng.bit_generator.state
        if on_generation:
            on_generation(st)
    return st


def de(objective: Callable[[np.ndarray], np.ndarray], dim: int, *, population: int = 32, generations: int = 20,
       seed: int = 0, state: Optional[dict] = None, on_generation: Optional[Callable[[dict], None]] = None) -> dict:
    """Differential evolution (scipy, vectorized, no polishing) from a seeded Latin hypercube.

    The state after each generation is the solver's whole state (its population as it holds it,
    their costs, its random generator, its count of evaluations and the order of the population
    it draws samples from, which it shuffles in place), so a resumed tune equals the
    uninterrupted one.

    Parameters
    ----------
    objective : callable
        Costs of a population: ``objective(x)`` with ``x`` of shape (population, dim) in the
        unit cube, one cost each.
    dim : int
        Number of tuned parameters.
    population, generations : int
        Candidates, and generations to run.
    seed : int
        The random generator's seed.
    state : dict, optional
        A checkpoint: the search resumes exactly where it was taken.
    on_generation : callable, optional
        ``on_generation(state)`` after each generation.

    Returns
    -------
    dict
        ``{"generation", "population", "costs", "g_x", "g_cost", "rng", "nfev", "order"}``.
    """
    from scipy.optimize._differentialevolution import DifferentialEvolutionSolver
    from scipy.stats import qmc

    done = 0 if state is None else int(state["generation"])
    st: Dict[str, Any] = dict(state or {}, generation=done)
    if generations - done <= 0:
        return st

    def vec(xT):   # scipy hands a generation as (dim, S)
        return np.asarray(objective(np.ascontiguousarray(xT.T)), dtype=float)

    def cb(intermediate_result):
        st["generation"] += 1
        st["population"] = np.array(solver.population)
        st["costs"] = np.array(solver.population_energies)
        st["g_x"], st["g_cost"] = np.array(intermediate_result.x), float(intermediate_result.fun)
        st["rng"] = solver.random_number_generator.bit_generator.state
        st["nfev"] = int(solver._nfev)
        st["order"] = [int(i) for i in solver._random_population_index]   # shuffled in place each draw
        if on_generation:
            on_generation(st)

    # (a resumed solver starts from the saved population and then takes the rest of its state)
    init = qmc.LatinHypercube(d=dim, seed=seed).random(population) if state is None else \
        np.clip(np.array(state["population"], dtype=float), 0.0, 1.0)
    solver = DifferentialEvolutionSolver(vec, [(0.0, 1.0)] * dim, maxiter=generations - done, init=init,
                                         rng=np.random.default_rng(seed), polish=False, vectorized=True,
                                         updating="deferred", tol=0.0, atol=0.0, callback=cb)
    with solver:
        if state is not None:
            pop, costs = np.array(state["population"], dtype=float), np.array(state["costs"], dtype=float)
            if pop.shape != solver.population.shape or costs.shape != solver.population_energies.shape:
                raise ConfigError(f"the checkpoint's population is {pop.shape}, this tune's "
                                  f"{solver.population.shape}")
            solver.population[...] = pop
            solver.population_energies[...] = costs
            solver.feasible[...] = True
            solver.constraint_violation[...] = 0.0
            solver.random_number_generator.bit_generator.state = state["rng"]
            solver._nfev = int(state["nfev"])
            solver._random_population_index[...] = np.array(state["order"], dtype=int)
        solver.solve()
    return st


def _strict(v: Any) -> Any:
    """``v`` as strict JSON data: arrays as lists, a non-finite number as the string "inf",
    "-inf" or "nan" (read back by :func:`_number`).
    """
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, dict):
        return {k: _strict(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_strict(x) for x in v]
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


def _number(v: Any) -> Any:
    if isinstance(v, list):
        return [_number(x) for x in v]
    return float(v) if isinstance(v, str) and v in ("inf", "-inf", "nan") else v


#: What each optimizer's checkpoint state holds.

#: What each optimizer's checkpoint state holds.
STATE_KEYS = {"pso": {"generation", "x", "v", "best_x", "best_cost", "g_x", "g_cost", "rng"},
              "de": {"generation", "population", "costs", "g_x", "g_cost", "rng", "nfev", "order"}}
