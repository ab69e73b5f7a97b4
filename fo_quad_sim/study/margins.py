"""Delay margins: the largest thrust-path delay a law flies within its RMSE bound, found by a
scan of every delay (stability is not monotone in the delay) or, for a monotone test, by bisection.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable, Dict, List, Optional, Tuple

from fo_quad_sim.study.sweep import RunSpec

__all__ = ["delay_margin", "scan_margin", "controller_margin", "margin_summary"]


def delay_margin(ok: Callable, *, resolution: float = 1e-3, hi: float = 0.5, probes: int = 1) -> Optional[float]:
    """Largest delay (a multiple of ``resolution``, at most ``hi``) with ``ok(tau)`` true,
    assuming ``ok`` holds from 0 up to the margin and fails beyond.

    Parameters
    ----------
    ok : callable
        With ``probes = 1``, ``ok(tau) -> bool``; with ``probes = P > 1``, ``ok(list of
        delays) -> list of bool`` (evaluated together, e.g. as one batch), and each round
        splits the bracket into ``P + 1`` parts.
    resolution : float
        The delay grid [s].
    hi : float
        The largest delay tried [s].
    probes : int
        Delays tried per round.

    Returns
    -------
    float or None
        The margin [s]; None when ``ok(0)`` already fails.
    """
    many = probes > 1
    ask = (lambda taus: ok(taus)) if many else (lambda taus: [ok(t) for t in taus])
    n_hi = int(round(hi / resolution))
    if many:
        if not ask([0.0])[0]:
            return None
        lo, up = 0, n_hi + 1      # ok(lo); "not ok" just beyond hi
    else:
        first = ask([0.0, n_hi * resolution])
        if not first[0]:
            return None
        if first[1]:
            return n_hi * resolution
        lo, up = 0, n_hi          # ok(lo), not ok(up)
    while up - lo > 1:
        if many:
            pts = sorted({lo + max(1, (up - lo) * (i + 1) // (probes + 1)) for i in range(probes)} - {up})
        else:
            pts = [(lo + up) // 2]
        res = ask([p_ * resolution for p_ in pts])
        for p_, good in zip(pts, res):
            if good:
                lo = max(lo, p_)
            else:
                up = min(up, p_)
                break
    return round(lo * resolution, 9)


def scan_margin(ok_many: Callable, *, resolution: float = 1e-3, hi: float = 0.5, scan: float = 1e-3,
                probes: int = 22, batch: Optional[int] = None) -> Tuple[Optional[float], List[Tuple[float, float]]]:
    """Delay margin that does not assume stability is monotone in the delay.

    Every multiple of ``scan`` on [0, ``hi``] is tried; the margin is the largest delay, on the
    ``resolution`` grid, below the *first* failing scan point, found by bisection between it
    and the scan point before it (none needed when ``scan`` is the resolution, the default:
    every delay tried).  A failure narrower than ``scan`` between two passing scan points can
    be missed.

    Parameters
    ----------
    ok_many : callable
        ``ok_many(list of delays) -> list of bool``.
    resolution : float
        The delay grid [s].
    hi : float
        The largest delay tried [s].
    scan : float
        Step of the scan [s].
    probes : int
        Delays handed to ``ok_many`` at a time in the bisection.
    batch : int, optional
        Scan points handed to ``ok_many`` at a time (default ``probes``).  Each point is
        judged on its own, so this changes how the work is grouped, never the result.

    Returns
    -------
    tuple
        ``(margin, failing)``: the margin [s] (None when tau = 0 already fails, ``hi`` when
        nothing failed) and every run of failing scan points as ``(first, last)`` delays, so
        a controller that fails, recovers and fails again shows it.
    """
    per = int(round(scan / resolution))
    n_hi = int(round(hi / resolution))
    grid = list(range(0, n_hi + 1, per))
    if grid[-1] != n_hi:
        grid.append(n_hi)
    good: Dict[int, bool] = {}
    step = max(1, batch or probes)
    for i in range(0, len(grid), step):
        chunk = grid[i:i + step]
        for k, g in zip(chunk, ok_many([k * resolution for k in chunk])):
            good[k] = bool(g)
    runs: List[List[int]] = []
    for i, k in enumerate(grid):
        if not good[k]:
            if runs and runs[-1][1] == i - 1:
                runs[-1][1] = i
            else:
                runs.append([i, i])
    failing = [(round(grid[a] * resolution, 9), round(grid[b] * resolution, 9)) for a, b in runs]
    first = next((k for k in grid if not good[k]), None)
    if first is None:
        return round(n_hi * resolution, 9), failing
    if first == 0:
        return None, failing
    lo, up = grid[grid.index(first) - 1], first
    while up - lo > 1:
        pts = sorted({lo + max(1, (up - lo) * (j + 1) // (probes + 1)) for j in range(max(1, probes))} - {up})
        for p_, g in zip(pts, ok_many([p_ * resolution for p_ in pts])):
            if g:
                lo = max(lo, p_)
            else:
                up = min(up, p_)
                break
    return round(lo * resolution, 9), failing


def _margin_runs(controller: str, beta: float, payload: float, taus: List[float], known_delay: bool,
                 resolution: float, gains: Optional[Dict[str, Any]] = None) -> List[Tuple[float, bool, float]]:
    """``(tau, stable, rmse)`` of a margin's runs at the delays ``taus``, flown as one batch (a
    task of :func:`controller_margin`).
    """
    from fo_quad_sim.run.batch import simulate_many

    def known(t):
        more = {"tau_hat": max(t, resolution / 10), "tau_estimation": False,
                "tau_max": max(0.6, t)} if known_delay else {}
        both = dict(gains or {}, **more)
        return {"gains": both} if both else {}

    logs = simulate_many([RunSpec("margin", controller, beta, payload, t).scenario(**known(t)) for t in taus])
    out = []
    for tau, lg in zip(taus, logs):
        r = lg.summary()
        out.append((tau, bool(r["stable"]), r["rmse"]))
    return out


def controller_margin(controller: str, *, beta: float = 0.5, payload: float = 2.0, factor: float = 2.0,
                      resolution: float = 1e-3, hi: float = 0.5, probes: int = 22, scan: float = 1e-3,
                      log: Callable[[str], None] = lambda m: None, known_delay: bool = False,
                      jobs: int = 1, gains: Optional[Dict[str, Any]] = None):
    """Delay margin of a controller: the largest thrust-path delay below which every run is
    stable with an RMSE within ``factor`` of the run at tau = 0, found by :func:`scan_margin`
    (stability is not monotone in the delay, so every delay on the scan is flown).

    Parameters
    ----------
    controller : str
        A law label (``lqr``, ``fopid``, ``rbf_adfobc``, ``rbf_adfobc_stable``).
    beta : float
        Fractional order of RBF-ADFOBC.
    payload : float
        The paper's payload d3 [m/s^2].
    factor : float
        Largest RMSE, as a multiple of the RMSE at tau = 0, a run may have and count.
    resolution, hi, scan : float
        As in :func:`scan_margin` [s].
    probes : int
        Delays run per round of the bisection, as one batch.
    log : callable
        Told of each run, a line at a time, as its batch ends.
    jobs : int
        Worker processes the batches are spread over (1: this process); the margin is the
        same for any number.
    known_delay : bool
        Our RBF-ADFOBC variant only: each run's ``tau_hat`` is its true delay and the online
        estimate is off.
    gains : dict, optional
        Law parameters changed for every run (merged over the label's own, e.g.
        ``{"tau_estimation": False}``).

    Returns
    -------
    tuple
        ``(margin, rmse_at_zero, evaluations, failing)``, ``failing`` the intervals of failing
        scan points.
    """
    from fo_quad_sim.study.pool import run_tasks
    from fo_quad_sim.study.sweep import MAX_BATCH_RUNS

    evals: Dict[float, float] = {}

    def run(taus):
        todo = [t for t in taus if t not in evals]
        if not todo:
            return
        # batches of equal size, at most MAX_BATCH_RUNS each, as many as a multiple of the
        # workers (so they finish together); each batch told as it ends
        parts = -(-len(todo) // MAX_BATCH_RUNS)
        if jobs > 1:
            parts = -(-max(parts, jobs) // jobs) * jobs
        size = -(-len(todo) // min(parts, len(todo)))
        tasks = [(_margin_runs, (controller, beta, payload, todo[j:j + size], known_delay, resolution,
                                         dict(gains or {})))
                 for j in range(0, len(todo), size)]
        for _i, found in run_tasks(tasks, jobs=jobs, executor="local", scheduler=None):
            for tau, stable, rmse in found:
                evals[tau] = rmse if stable else math.inf
                log(f"  tau {tau:.3f} s: " + ("unstable" if not stable else f"RMSE {rmse:.4f}"))

    run([0.0])
    base = evals[0.0]

    def ok_many(taus):
        run(list(taus))
        return [math.isfinite(evals[t]) and evals[t] <= factor * base for t in taus]

    # The whole scan at once: run() splits it into batches of at most MAX_BATCH_RUNS runs (the
    # most whose logs one batch keeps in memory).
    n_scan = int(round(hi / scan)) + 1
    m, failing = scan_margin(ok_many, resolution=resolution, hi=hi, scan=scan, probes=probes, batch=n_scan)
    return m, base, evals, failing




def margin_summary(controller: str) -> Dict[str, Any]:
    """``controller_margin`` at the defaults, as the report stores it (picklable task)."""
    t0 = time.perf_counter()
    m, base, evals, failing = controller_margin(controller)
    return {"margin": m, "rmse_tau0": base, "evaluations": len(evals), "failing": [list(f) for f in failing],
            "wall_time": round(time.perf_counter() - t0, 3)}


