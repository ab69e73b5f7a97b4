"""Gain tuning: a law's gains chosen by an optimizer on a set of scenarios.

A :class:`TuneConfig` names the law, the scenarios (each a scenario mapping over the defaults,
and/or ``samples``: vehicles drawn as a Monte Carlo study draws them, for a tune whose cost is
the mean over an uncertain fleet, see :meth:`TuneConfig.sample_study`), the parameters with
their bounds and scale (``linear`` or ``log``; ``q[1]`` is the second entry of a vector gain)
and the cost of a candidate: the mean over the scenarios (``aggregate: max``: the worst of
them, a minimax tune) of

    RMSE + u_weight * mean(u1..u4 RMS)        (stable)
    unstable_penalty * (2 - fraction of the run flown)   (unstable: worse than any stable cost
                                                          below the penalty, the earlier the worse)

Two optimizers work on the unit cube (each parameter mapped to [0, 1] on its scale):
:func:`pso` (particle swarm, as the paper tuned its FOPID) and differential evolution
(``scipy.optimize.differential_evolution``, vectorized: a generation is one call of the
objective).  Every generation is one batch of candidates x scenarios for the batched runner
(:func:`fo_quad_sim.study.sweep.run_scenarios`, local pool or Dask).  Both are seeded and
write a checkpoint after each generation (the optimizer's whole state, its random generator
included); a run given the checkpoint goes on from it exactly, so an interrupted and resumed
tune ends where the uninterrupted one does.  The best candidate is
returned only if it flew every scenario stably.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import check_seed, spec_of
from fo_quad_sim.model.scenario import Scenario, scenario_from_mapping

__all__ = ["Param", "TuneConfig", "pso", "de", "tune", "gains_file", "Evaluation", "AGGREGATES"]

#: How a candidate's per-scenario costs make its cost (``aggregate`` of a tune config).
AGGREGATES: Dict[str, Callable[[Sequence[float]], float]] = {"mean": np.mean, "max": np.max}


@dataclass(frozen=True)
class Param:
    """One tuned parameter: ``name`` (a field of the law's config, ``name[i]`` for entry i of a
    vector), bounds and scale.
    """

    name: str
    low: float
    high: float
    scale: str = "linear"

    def __post_init__(self) -> None:
        if self.scale not in ("linear", "log"):
            raise ConfigError(f"tune parameter {self.name}: scale must be linear or log, got {self.scale!r}")
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                 for v in (self.low, self.high))
        if not ok or not self.low < self.high or (self.scale == "log" and self.low <= 0):
            raise ConfigError(f"tune parameter {self.name}: need finite low < high (> 0 on a log scale), "
                              f"got [{self.low!r}, {self.high!r}]")

    def value(self, u: float) -> float:
        """The parameter at unit coordinate ``u`` in [0, 1]."""
        u = min(1.0, max(0.0, float(u)))
        if u in (0.0, 1.0):   # the bounds themselves, exactly (exp(log(b)) may round off b)
            return float(self.high if u == 1.0 else self.low)
        if self.scale == "log":
            v = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            v = self.low + u * (self.high - self.low)
        return float(min(self.high, max(self.low, v)))   # exp and log may round past a bound

    def unit(self, v: float) -> float:
        """The unit coordinate of value ``v``."""
        if self.scale == "log":
            return (math.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (v - self.low) / (self.high - self.low)


def _check_param(law: str, p: "Param", base: str, default: Any, spec: Any) -> None:
    """A tuned parameter names one number of the law: an entry of a vector gain by its index, a
    scalar gain without one, with bounds inside the gain's own range.
    """
    indexed = "[" in p.name
    if isinstance(default, (list, tuple)):
        if not indexed:
            raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} is a vector of {len(default)}; tune its "
                              f"entries by index, {base}[0]..{base}[{len(default) - 1}]")
        idx = p.name[len(base):]
        if not (idx.startswith("[") and idx.endswith("]") and idx[1:-1].isdigit()):
            raise ConfigError(f"tune parameter {p.name!r}: write an entry as {base}[i], i a whole number")
        if not int(idx[1:-1]) < len(default):
            raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} has {len(default)} entries, "
                              f"{base}[0]..{base}[{len(default) - 1}]")
    elif indexed:
        raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} is a single number, not a vector; "
                          f"name it {base}")
    elif isinstance(default, bool) or not isinstance(default, (int, float)):
        raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} is not a number ({default!r}); "
                          "only numeric gains can be tuned")
    if spec is not None and not (spec.contains(p.low) and spec.contains(p.high)):
        raise ConfigError(f"tune parameter {p.name!r}: bounds [{p.low:g}, {p.high:g}] leave {law}.{base}'s own "
                          f"range ({spec.range_text()})")


#: Bounds of a tune's size: a generation flies ``population`` candidates on every scenario.
MAX_POPULATION = 10_000
MAX_GENERATIONS = 100_000


@dataclass(frozen=True)
class TuneConfig:
    """What to tune, on what, and how (see the module docstring and config/tune_*.yaml)."""

    law: str
    params: Tuple[Param, ...]
    scenarios: Tuple[Mapping[str, Any], ...] = ({},)
    u_weight: float = 0.0
    unstable_penalty: float = 100.0
    optimizer: str = "de"
    generations: int = 20
    population: int = 32
    seed: int = 0
    duration: Optional[float] = None     # overrides every scenario's duration (and window)
    base_gains: Mapping[str, Any] = field(default_factory=dict)   # fixed gains beside the tuned ones
    samples: Mapping[str, Any] = field(default_factory=dict)      # {count, seed, Monte Carlo ranges}; flown too
    aggregate: str = "mean"              # a candidate's cost over its scenarios: mean or max (the worst)

    def __post_init__(self) -> None:
        from fo_quad_control.contract import get_spec

        try:
            spec = get_spec(self.law)
        except Exception as exc:
            raise ConfigError(f"tune law: {exc}") from None
        if not self.params:
            raise ConfigError("tune needs at least one parameter")
        if self.optimizer not in ("de", "pso"):
            raise ConfigError(f"tune optimizer must be de or pso, got {self.optimizer!r}")
        if not isinstance(self.aggregate, str) or self.aggregate not in AGGREGATES:
            raise ConfigError(f"tune aggregate must be mean or max, got {self.aggregate!r}")
        for name, lo, hi in (("generations", 1, MAX_GENERATIONS), ("population", 5, MAX_POPULATION)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                cost = "; a generation flies population x scenarios runs" if name == "population" else ""
                raise ConfigError(f"tune {name} must be a whole number in {lo}..{hi}, got {v!r}{cost}")
        check_seed("tune seed", self.seed)
        if not (isinstance(self.u_weight, (int, float)) and self.u_weight >= 0):
            raise ConfigError(f"tune u_weight must be >= 0, got {self.u_weight!r}")
        if not (isinstance(self.unstable_penalty, (int, float)) and self.unstable_penalty > 0):
            raise ConfigError(f"tune unstable_penalty must be > 0, got {self.unstable_penalty!r}")
        if not isinstance(self.samples, Mapping):
            raise ConfigError(f"tune samples must be a mapping {{count, seed, ...}}, got {self.samples!r}")
        if not self.scenarios and not self.samples:
            raise ConfigError("tune needs at least one scenario (scenarios or samples)")
        # every parameter names a field of the law, and the scenarios and gains build
        fields_ = set(spec.config_type.__dataclass_fields__)
        defaults_ = spec.config_type()
        for p in self.params:
            base = p.name.split("[", 1)[0]
            if base not in fields_:
                raise ConfigError(f"tune parameter {p.name!r}: {self.law} has no gain {base!r} "
                                  f"(its gains: {sorted(f for f in fields_ if not f.startswith('_'))})")
            _check_param(self.law, p, base, getattr(defaults_, base), spec_of(spec.config_type, base))
        self.scenario_list()
        # the corners of the box and its middle make valid gains of the law (checked before any run)
        for corner in (0.0, 0.5, 1.0):
            gains = self.gains_of([corner] * len(self.params))
            try:
                spec.config_type.from_dict(dict(gains))
            except (ConfigError, TypeError, ValueError) as exc:
                raise ConfigError(f"tune params: at the {'low' if corner == 0 else 'middle' if corner else 'high'} "
                                  f"end of every range the gains are refused by {self.law}: {exc}") from None

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], **overrides: Any) -> "TuneConfig":
        """From a YAML mapping (``tune:`` or top level); ``overrides`` (CLI flags) win when not None."""
        if "tune" in data and len(data) == 1:
            data = data["tune"]
        if not isinstance(data, Mapping) or not data:
            raise ConfigError(f"the tune: section is empty or not a mapping (got {data!r}); it needs at least "
                              "law and params")
        data = dict(data, **{k: v for k, v in overrides.items() if v is not None})
        known = {"law", "params", "scenarios", "u_weight", "unstable_penalty", "optimizer", "generations",
                 "population", "seed", "duration", "base_gains", "samples", "aggregate"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown tune key(s) {unknown}; allowed: {sorted(known)}")
        if "law" not in data or "params" not in data:
            raise ConfigError("tune needs law and params")
        raw = data["params"]
        if not isinstance(raw, Mapping):
            raise ConfigError("tune params must map each name to [low, high] or [low, high, log]")
        params = []
        for name, spec in raw.items():
            if isinstance(spec, Mapping):
                params.append(Param(str(name), spec.get("low"), spec.get("high"), spec.get("scale", "linear")))
            elif isinstance(spec, (list, tuple)) and len(spec) in (2, 3):
                params.append(Param(str(name), spec[0], spec[1], spec[2] if len(spec) == 3 else "linear"))
            else:
                raise ConfigError(f"tune parameter {name}: give [low, high] or [low, high, log], got {spec!r}")
        scs = data.get("scenarios", [] if data.get("samples") else [{}])
        if not isinstance(scs, (list, tuple)) or not all(isinstance(s, Mapping) for s in scs):
            raise ConfigError("tune scenarios must be a list of scenario mappings")
        kw = {k: v for k, v in data.items() if k not in ("params", "scenarios")}
        return cls(params=tuple(params), scenarios=tuple(dict(s) for s in scs), **kw)

    def gains_of(self, u: Sequence[float]) -> Dict[str, Any]:
        """The law's gains for unit coordinates ``u`` (fixed gains first, then the tuned ones)."""
        from fo_quad_control.contract import get_spec

        cfg = get_spec(self.law).config_type()
        gains: Dict[str, Any] = dict(self.base_gains)
        for p, x in zip(self.params, u):
            v = p.value(x)
            if "[" in p.name:
                base, idx = p.name[:-1].split("[", 1)
                cur = list(gains.get(base, getattr(cfg, base)))
                cur[int(idx)] = v
                gains[base] = tuple(cur)
            else:
                gains[p.name] = v
        return gains

    def sample_study(self):
        """The Monte Carlo study whose samples the tune flies besides its scenarios (None without
        ``samples``): ``count`` vehicles from ``seed`` (default 0), drawn from the study's
        distributions (``mass``, ``inertia``, ``payload``, ``tau``, ``gust``, ``jitter``,
        ``noise``; the defaults of ``fo-quad montecarlo`` where not given).  Sample ``i`` is
        the ``i``-th vehicle of ``fo-quad montecarlo --seed SEED`` with the same ranges, so a
        tune on seed 1 can be checked on the study's seed 0.
        """
        if not self.samples:
            return None
        from fo_quad_sim.study.montecarlo import MonteCarloConfig

        s = dict(self.samples)
        ranges = {"mass", "inertia", "payload", "tau", "gust", "jitter", "noise"}
        unknown = sorted(set(s) - ranges - {"count", "seed"})
        if unknown:
            raise ConfigError(f"unknown tune samples key(s) {unknown}; allowed: {sorted(ranges | {'count', 'seed'})}")
        count = s.pop("count", None)
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 10_000:
            raise ConfigError(f"tune samples count must be a whole number in 1..10000, got {count!r}")
        try:
            return MonteCarloConfig(samples=count, seed=s.pop("seed", 0), laws=(self.law,),
                                    duration=30.0 if self.duration is None else self.duration, **s)
        except ConfigError as exc:
            raise ConfigError(f"tune samples: {exc}") from None

    def scenario_list(self) -> List[Scenario]:
        """The scenarios (the law set on each; ``duration`` applied), then the samples' vehicles."""
        out = []
        for i, m in enumerate(self.scenarios):
            m = dict(m)
            if self.duration is not None:
                m["duration"] = self.duration
                m.setdefault("window", (0.0, min(30.0, self.duration)))
            try:
                out.append(scenario_from_mapping(dict(m, controller=self.law)))
            except (ConfigError, ValueError) as exc:
                raise ConfigError(f"tune scenario {i + 1}: {exc}") from None
        mc = self.sample_study()
        if mc is not None:
            from fo_quad_sim.study.montecarlo import sample_factors, scenario_of

            out += [scenario_of(mc, self.law, i, f) for i, f in enumerate(sample_factors(mc))]
        return out


@dataclass
class Evaluation:
    """What one generation's runs gave: per candidate its cost, whether every scenario flew
    stably, and the per-scenario RMSE.
    """

    cost: np.ndarray
    stable: np.ndarray
    rmse: List[List[Optional[float]]]


def evaluate(cfg: TuneConfig, U: np.ndarray, *, run=None) -> Evaluation:
    """Costs of the candidates ``U`` (candidates x parameters, unit coordinates): every candidate
    on every scenario, one call of ``run`` (default :func:`run_scenarios` on the local pool).
    """
    from fo_quad_sim.study.sweep import run_scenarios

    base = cfg.scenario_list()
    scs = [sc.with_(gains=cfg.gains_of(u)) for u in U for sc in base]
    res = (run or run_scenarios)(scs)
    k = len(base)
    cost, stable, rmse = np.empty(len(U)), np.zeros(len(U), dtype=bool), []
    for i in range(len(U)):
        part = res[i * k:(i + 1) * k]
        c = []
        for s in part:
            if s["stable"]:
                u = [v for v in s["u_rms"] if v is not None]
                c.append(s["rmse"] + cfg.u_weight * (sum(u) / len(u) if u else 0.0))
            else:
                flown = s["steps"] / max(1, int(round(s["duration"] / base[0].dt)))
                c.append(cfg.unstable_penalty * (2.0 - min(1.0, flown)))
        cost[i] = float(AGGREGATES[cfg.aggregate](c))
        stable[i] = all(s["stable"] for s in part)
        rmse.append([s["rmse"] for s in part])
    return Evaluation(cost, stable, rmse)


# ---------------------------------------------------------------------------
# Optimizers on the unit cube.  ``objective(U) -> costs`` takes a whole generation.

def pso(objective: Callable[[np.ndarray], np.ndarray], dim: int, *, population: int = 32, generations: int = 20,
        seed: int = 0, state: Optional[dict] = None, on_generation: Optional[Callable[[dict], None]] = None,
        w: float = 0.72, c1: float = 1.49, c2: float = 1.49) -> dict:
    """Particle swarm (global best, inertia ``w``, clamped to the cube); returns the final state
    ``{"generation", "x", "v", "best_x", "best_cost", "g_x", "g_cost", "rng"}``.  ``state`` (a
    checkpoint) resumes exactly where it was taken.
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
    """Differential evolution (scipy, vectorized, no polishing) from a seeded Latin hypercube;
    returns ``{"generation", "population", "costs", "g_x", "g_cost", "rng", "nfev", "order"}``.

    The state after each generation is the solver's whole state (its population as it holds it,
    their costs, its random generator, its count of evaluations and the order of the population
    it draws samples from, which it shuffles in place): ``state`` (a checkpoint)
    resumes exactly where it was taken, so a resumed tune equals the uninterrupted one.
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
_STATE_KEYS = {"pso": {"generation", "x", "v", "best_x", "best_cost", "g_x", "g_cost", "rng"},
               "de": {"generation", "population", "costs", "g_x", "g_cost", "rng", "nfev", "order"}}
CHECKPOINT_FORMAT = "fo_quad tune checkpoint 2"


def read_checkpoint(path: str, cfg: "TuneConfig") -> Dict[str, Any]:
    """A checkpoint of this tune, or :class:`ConfigError` naming the file and what is wrong with it."""
    what = f"--checkpoint {path}"
    try:
        saved = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{what}: cannot be read ({exc})") from None
    except ValueError as exc:
        raise ConfigError(f"{what} is damaged: not JSON ({exc}); remove it to start the tune afresh") from None
    if not isinstance(saved, dict) or saved.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError(f"{what} is not a checkpoint of fo-quad tune (no \"format\": \"{CHECKPOINT_FORMAT}\"); "
                          "give another path, or remove it to start afresh")
    if saved.get("config") != _config_key(cfg):
        raise ConfigError(f"{what} was written for another tune configuration")
    state = saved.get("state")
    need = _STATE_KEYS[cfg.optimizer]
    if not isinstance(state, dict) or not need <= set(state) or not isinstance(saved.get("history"), list):
        raise ConfigError(f"{what} is damaged: its {cfg.optimizer} state lacks "
                          f"{sorted(need - set(state or {})) if isinstance(state, dict) else 'everything'}")
    saved["state"] = {k: (_number(v) if k != "rng" else v) for k, v in state.items()}
    saved["history"] = [_number(v) for v in saved["history"]]
    saved["best_cost"] = _number(saved.get("best_cost"))
    return saved


def tune(cfg: TuneConfig, *, checkpoint: Optional[str] = None, run=None,
         progress: Optional[Callable[[int, int, float], None]] = None,
         resumed: Optional[Callable[[int], None]] = None) -> Dict[str, Any]:
    """Tune (see the module docstring): ``{"gains", "cost", "rmse", "stable", "generations",
    "history", "resumed_at"}``.  ``checkpoint``: a JSON file written (atomically) after every
    generation and, if present, resumed from exactly (``resumed(generation)`` is told where).
    Raises :class:`ConfigError` when no candidate flew every scenario stably, or when the
    checkpoint is damaged or another tune's.
    """
    from fo_quad_sim.study.outdir import fsync_write

    dim = len(cfg.params)
    best: Dict[str, Any] = {"cost": math.inf, "u": None, "rmse": None}
    history: List[float] = []
    state = None
    if checkpoint and os.path.exists(checkpoint):
        saved = read_checkpoint(checkpoint, cfg)
        state, history = saved["state"], saved["history"]
        if saved.get("best_u") is not None:
            best.update(cost=saved["best_cost"], u=saved["best_u"], rmse=saved["best_rmse"])
        if resumed:
            resumed(int(state["generation"]))
    start = 0 if state is None else int(state["generation"])

    def objective(U):
        ev = evaluate(cfg, U, run=run)
        for i in np.flatnonzero(ev.stable):
            if ev.cost[i] < best["cost"]:
                best.update(cost=float(ev.cost[i]), u=[float(x) for x in U[i]], rmse=ev.rmse[i])
        return ev.cost

    def on_generation(st):
        history.append(best["cost"])
        if checkpoint:
            doc = {"format": CHECKPOINT_FORMAT, "config": _config_key(cfg), "state": st, "history": history,
                   "best_u": best["u"], "best_cost": best["cost"], "best_rmse": best["rmse"]}
            fsync_write(Path(checkpoint), json.dumps(_strict(doc), allow_nan=False))
        if progress:
            progress(int(st["generation"]), cfg.generations, best["cost"])

    opt = pso if cfg.optimizer == "pso" else de
    opt(objective, dim, population=cfg.population, generations=cfg.generations, seed=cfg.seed, state=state,
        on_generation=on_generation)
    if best["u"] is None:
        raise ConfigError("tune: no candidate flew every scenario stably; widen or move the bounds")
    gains = cfg.gains_of(best["u"])
    return {"law": cfg.law, "gains": {k: (list(v) if isinstance(v, tuple) else v) for k, v in gains.items()},
            "cost": best["cost"], "rmse": best["rmse"], "stable": True,
            "generations": max(cfg.generations, start), "history": history, "resumed_at": start or None}


def _config_key(cfg: TuneConfig) -> str:
    return json.dumps({"law": cfg.law, "params": [(p.name, p.low, p.high, p.scale) for p in cfg.params],
                       "scenarios": [dict(s) for s in cfg.scenarios], "u_weight": cfg.u_weight,
                       "penalty": cfg.unstable_penalty, "optimizer": cfg.optimizer, "population": cfg.population,
                       "seed": cfg.seed, "duration": cfg.duration, "base": dict(cfg.base_gains),
                       **({"samples": dict(cfg.samples)} if cfg.samples else {}),
                       **({"aggregate": cfg.aggregate} if cfg.aggregate != "mean" else {})},
                      sort_keys=True, default=list)


def gains_file(law: str, gains: Mapping[str, Any], *, comment: str = "") -> str:
    """A ROS 2 parameter file setting ``law`` and its gains on both controller nodes; ``fo-quad
    sim/run --config`` read the same file (its ``controller`` and ``<law>.<gain>`` entries).
    """
    import yaml

    params: Dict[str, Any] = {"controller": law}
    for k, v in gains.items():
        params[f"{law}.{k}"] = list(v) if isinstance(v, (list, tuple)) else v
    doc = {node: {"ros__parameters": dict(params)} for node in ("position_controller", "attitude_controller")}
    class _NoAlias(yaml.SafeDumper):   # ROS parameter files refuse YAML aliases
        def ignore_aliases(self, data):
            return True

    head = "".join(f"# {line}\n" for line in comment.splitlines()) if comment else ""
    return head + yaml.dump(doc, Dumper=_NoAlias, sort_keys=False)
