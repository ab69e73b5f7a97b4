"""The paper's grids A-D (SCENARIOS.md), run in parallel, and the delay margin.

Runs are independent in-process simulations, so they go to a process pool
(``executor="local"``) or to a dask.distributed cluster (``executor="dask"``).
Each run returns its metrics; figures re-run nothing (the logs of the runs they need are
returned with them).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple

from .scenario import Scenario

__all__ = ["RunSpec", "grid_runs", "run_specs", "delay_margin", "controller_margin", "START_YAW", "BETAS"]

BETAS = (-0.9, -0.5, -0.1, 0.0, 0.1, 0.5, 0.9)
CELLS_CD = ((2.0, 0.05), (2.0, 0.10), (4.0, 0.05), (4.0, 0.10))
#: Initial yaw per controller: the conventions that reproduce Table 19 (SCENARIOS.md).
START_YAW = {"lqr": 0.0, "fopid": math.pi, "rbf_adfobc": 0.0}


@dataclass(frozen=True)
class RunSpec:
    """One run of a grid: ``key`` is ``grid/controller/beta/payload/tau``."""

    grid: str
    controller: str
    beta: float
    payload: float
    tau: float

    @property
    def key(self) -> str:
        return f"{self.grid}/{self.controller}/{self.beta:g}/{self.payload:g}/{self.tau:g}"

    def scenario(self, **overrides: Any) -> Scenario:
        return Scenario(controller=self.controller, beta=self.beta, payload=self.payload, tau=self.tau,
                        initial_yaw=START_YAW[self.controller], **overrides)


def grid_runs(grids: Iterable[str] = "ABCD", betas: Sequence[float] = BETAS) -> List[RunSpec]:
    """The runs of the grids (A: payloads at tau 0; B: delays at payload 0; C: both; D: three laws)."""
    out: List[RunSpec] = []
    for g in grids:
        if g == "A":
            out += [RunSpec("A", "rbf_adfobc", b, pl, 0.0) for pl in (0.0, 2.0, 4.0, 6.0) for b in betas]
        elif g == "B":
            out += [RunSpec("B", "rbf_adfobc", b, 0.0, tau) for tau in (0.05, 0.10) for b in betas]
        elif g == "C":
            out += [RunSpec("C", "rbf_adfobc", b, pl, tau) for pl, tau in CELLS_CD for b in betas]
        elif g == "D":
            out += [RunSpec("D", c, 0.5, pl, tau) for c in ("fopid", "lqr", "rbf_adfobc") for pl, tau in CELLS_CD]
        else:
            raise ValueError(f"grid must be one of A, B, C, D; got {g!r}")
    return out


def _one(args) -> Tuple[str, Dict[str, Any], Optional[dict]]:
    spec, overrides, keep_log = args
    from .runner import simulate

    t0 = time.perf_counter()
    log = simulate(spec.scenario(**overrides))
    s = log.summary()
    s["wall_time"] = round(time.perf_counter() - t0, 3)
    s["grid"] = spec.grid
    trace = None
    if keep_log:
        step = max(1, len(log.t) // 3000)  # figures need ~3000 points, not 30000
        trace = {"t": log.t[::step].tolist(), "pos": log.x[::step][:, [0, 2, 4]].tolist(),
                 "ref": log.ref[::step, :3].tolist(), "u": log.u[::step].tolist()}
    return spec.key, s, trace


def run_specs(specs: Sequence[RunSpec], *, jobs: int = 2, executor: str = "local", scheduler: Optional[str] = None,
              overrides: Optional[Dict[str, Any]] = None, keep_logs: bool = False,
              progress: Optional[Callable[[int, int, str], None]] = None):
    """Run ``specs``; return ``({key: summary}, {key: trace})``.

    ``executor``: ``local`` (a process pool of ``jobs`` workers; 1 runs in this process)
    or ``dask`` (a dask.distributed ``Client`` on ``scheduler``, or a cluster object).
    """
    overrides = dict(overrides or {})
    # Deduplicate: grid C's beta = 0.5 column and grid D's RBF-ADFOBC row are the same runs.
    same: Dict[tuple, List[RunSpec]] = {}
    for sp in specs:
        same.setdefault((sp.controller, sp.beta, sp.payload, sp.tau), []).append(sp)
    tasks = [(group[0], overrides, keep_logs) for group in same.values()]
    by_key = {group[0].key: group for group in same.values()}
    results: Dict[str, Any] = {}
    traces: Dict[str, Any] = {}
    done = 0

    def record(item):
        nonlocal done
        key, s, trace = item
        for sp in by_key[key]:
            results[sp.key] = dict(s, grid=sp.grid)
            if trace is not None:
                traces[sp.key] = trace
        done += 1
        if progress:
            progress(done, len(tasks), key)

    if executor == "local":
        if jobs <= 1:
            for t in tasks:
                record(_one(t))
        else:
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(jobs) as ex:
                futs = [ex.submit(_one, t) for t in tasks]
                for f in as_completed(futs):
                    record(f.result())
    elif executor == "dask":
        from distributed import Client, as_completed as das_completed

        if scheduler is None:
            raise ValueError("--executor dask needs --scheduler ADDRESS")
        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        try:
            futs = client.map(_one, tasks, pure=False)
            for f in das_completed(futs):
                record(f.result())
        finally:
            if client is not scheduler:
                client.close()
    else:
        raise ValueError(f"executor must be 'local' or 'dask', got {executor!r}")
    return results, traces


def delay_margin(ok: Callable[[float], bool], *, resolution: float = 1e-3, hi: float = 0.5) -> Optional[float]:
    """Largest delay (a multiple of ``resolution``, at most ``hi``) with ``ok(tau)`` true.

    Assumes ``ok`` holds from 0 up to the margin and fails beyond (bisection on the
    integer multiples of ``resolution``).  Returns None when ``ok(0)`` already fails.
    """
    n_hi = int(round(hi / resolution))
    if not ok(0.0):
        return None
    if ok(n_hi * resolution):
        return n_hi * resolution
    lo, up = 0, n_hi          # ok(lo), not ok(up)
    while up - lo > 1:
        mid = (lo + up) // 2
        if ok(mid * resolution):
            lo = mid
        else:
            up = mid
    return round(lo * resolution, 9)


def controller_margin(controller: str, *, beta: float = 0.5, payload: float = 2.0, factor: float = 2.0,
                      resolution: float = 1e-3, hi: float = 0.5, log: Callable[[str], None] = lambda m: None):
    """Delay margin of a controller: the largest thrust-path delay with a stable run and an RMSE
    within ``factor`` of the run at tau = 0.  Returns ``(margin, rmse_at_zero, evaluations)``.
    """
    from .runner import simulate

    def rmse(tau):
        s = RunSpec("margin", controller, beta, payload, tau).scenario()
        r = simulate(s).summary()
        log(f"  tau {tau:.3f} s: " + ("unstable" if not r["stable"] else f"RMSE {r['rmse']:.4f}"))
        return r["rmse"] if r["stable"] else math.inf

    base = rmse(0.0)
    evals = {0.0: base}

    def ok(tau):
        if tau not in evals:
            evals[tau] = rmse(tau)
        return math.isfinite(evals[tau]) and evals[tau] <= factor * base

    m = delay_margin(ok, resolution=resolution, hi=hi)
    return m, base, evals


def progress_bar(done: int, total: int, key: str, *, stream=sys.stderr, width: int = 30) -> None:
    """A one-line progress bar on stderr."""
    filled = int(width * done / total) if total else width
    stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {key[:40]:40s}")
    if done == total:
        stream.write("\n")
    stream.flush()
