"""Gain tuning: a law's gains chosen by an optimizer on a set of scenarios.

A :class:`~fo_quad_sim.study.tune_config.TuneConfig` names the law, the scenarios (each a
scenario mapping over the defaults, and/or ``samples``: vehicles drawn as a Monte Carlo study
draws them, for a tune whose cost is the mean over an uncertain fleet, see
:meth:`TuneConfig.sample_study`), the parameters with
their bounds and scale (``linear`` or ``log``; ``q[1]`` is the second entry of a vector gain)
and the cost of a candidate: the mean over the scenarios (``aggregate: max``: the worst of
them, a minimax tune) of

    RMSE + u_weight * mean(u1..u4 RMS)        (stable)
    unstable_penalty * (2 - fraction of the run flown)   (unstable: worse than any stable cost
                                                          below the penalty, the earlier the worse)

Two optimizers work on the unit cube (each parameter mapped to [0, 1] on its scale):
:func:`~fo_quad_sim.study.optimizers.pso` (particle swarm, as the paper tuned its FOPID) and differential evolution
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional

import numpy as np

from fo_quad_msgs.errors import ConfigError
from fo_quad_sim.study.optimizers import STATE_KEYS, _number, _strict, de, pso
from fo_quad_sim.study.tune_config import AGGREGATES, Param, TuneConfig

__all__ = ["Param", "TuneConfig", "pso", "de", "tune", "gains_file", "Evaluation", "AGGREGATES", "evaluate",
           "read_checkpoint", "CHECKPOINT_FORMAT", "_strict"]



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
    need = STATE_KEYS[cfg.optimizer]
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
    """Tune a law's gains (see the module docstring).

    Parameters
    ----------
    cfg : TuneConfig
        What to tune, on which scenarios, and how.
    checkpoint : str, optional
        A JSON file written (atomically) after every generation and, if present, resumed from
        exactly.
    run : callable, optional
        How a generation's scenarios are flown: ``run(scenarios) -> summaries`` (default
        :func:`~fo_quad_sim.study.sweep.run_scenarios`).
    progress : callable, optional
        ``progress(generation, generations, best cost)``.
    resumed : callable, optional
        ``resumed(generation)``: told where a checkpoint resumed.

    Returns
    -------
    dict
        ``{"gains", "cost", "rmse", "stable", "generations", "history", "resumed_at"}``.

    Raises
    ------
    ConfigError
        When no candidate flew every scenario stably, or the checkpoint is damaged or another
        tune's.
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

    Parameters
    ----------
    law : str
        The law's name.
    gains : mapping
        Gain name to value.
    comment : str
        Lines for the file's header (how to fly it again).

    Returns
    -------
    str
        The YAML text.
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
