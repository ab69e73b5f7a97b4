"""The paper's grids A-D (Section 5), run as batches in parallel (the margins: :mod:`~fo_quad_sim.study.margins`).

The runs are stepped together by the batched runner (:mod:`fo_quad_sim.run.batch`): the grid is
split into a few batches that go to a process pool (``executor="local"``) or to a
dask.distributed cluster (``executor="dask"``).  Each run returns its metrics; figures
re-run nothing (the logs of the runs they need are returned with them).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple

from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.study.pool import chunks, run_tasks

__all__ = ["RunSpec", "grid_runs", "run_specs", "run_scenarios", "START_YAW", "BETAS", "ensemble_specs",
           "ensemble_summary", "LAWS", "RBF_LAWS", "MAX_BATCH_RUNS"]

BETAS = (-0.9, -0.5, -0.1, 0.0, 0.1, 0.5, 0.9)
CELLS_CD = ((2.0, 0.05), (2.0, 0.10), (4.0, 0.05), (4.0, 0.10))
#: Initial yaw per controller: the conventions that reproduce Table 19 (docs/findings.md).
START_YAW = {"lqr": 0.0, "fopid": math.pi, "rbf_adfobc": 0.0, "rbf_adfobc_stable": 0.0}
#: The laws a study runs, by label: (registered controller, gains).  ``rbf_adfobc`` is the
#: default variant (ours, ``predictor``); ``rbf_adfobc_stable`` the paper's structure with our
#: documented deviations, kept beside it.
LAWS = {"fopid": ("fopid", {}), "lqr": ("lqr", {}), "rbf_adfobc": ("rbf_adfobc", {}),
        "rbf_adfobc_stable": ("rbf_adfobc", {"variant": "stable"})}
RBF_LAWS = ("rbf_adfobc", "rbf_adfobc_stable")


@dataclass(frozen=True)
class RunSpec:
    """One run of a grid: ``key`` is ``grid/controller/beta/payload/tau``; ``controller`` is a
    label of :data:`LAWS` (or any registered law).
    """

    grid: str
    controller: str
    beta: float
    payload: float
    tau: float
    offset: float = 0.0     # start offset in x [m] (round-off ensembles); 0 for the paper's runs

    @property
    def key(self) -> str:
        """The run's name in results.json, e.g. ``D/lqr/0.5/2/0.05``."""
        k = f"{self.grid}/{self.controller}/{self.beta:g}/{self.payload:g}/{self.tau:g}"
        return k + (f"@{self.offset:g}" if self.offset else "")

    def scenario(self, **overrides: Any) -> Scenario:
        """The run's scenario, with ``overrides`` applied."""
        if self.offset:
            overrides.setdefault("initial_position", (self.offset, 0.0, 0.0))
        law, gains = LAWS.get(self.controller, (self.controller, {}))
        if gains:
            overrides["gains"] = dict(gains, **overrides.get("gains", {}))
        return Scenario(controller=law, beta=self.beta, payload=self.payload, tau=self.tau,
                        initial_yaw=START_YAW.get(self.controller, 0.0), **overrides)


def grid_runs(grids: Iterable[str] = "ABCD", betas: Sequence[float] = BETAS,
              rbf: Sequence[str] = RBF_LAWS) -> List[RunSpec]:
    """The runs of the paper's grids.

    Parameters
    ----------
    grids : iterable of str
        Any of ``A`` (payloads at tau 0), ``B`` (delays at payload 0), ``C`` (both) and ``D``
        (the baselines and RBF-ADFOBC at the Table 19 cells).
    betas : sequence of float
        The fractional orders of grids A-C.
    rbf : sequence of str
        The RBF-ADFOBC labels run (ours and ``stable``).

    Returns
    -------
    list of RunSpec
        One per run; ``RunSpec.scenario()`` gives its scenario.
    """
    out: List[RunSpec] = []
    for g in grids:
        if g == "A":
            out += [RunSpec("A", r, b, pl, 0.0) for r in rbf for pl in (0.0, 2.0, 4.0, 6.0) for b in betas]
        elif g == "B":
            out += [RunSpec("B", r, b, 0.0, tau) for r in rbf for tau in (0.05, 0.10) for b in betas]
        elif g == "C":
            out += [RunSpec("C", r, b, pl, tau) for r in rbf for pl, tau in CELLS_CD for b in betas]
        elif g == "D":
            out += [RunSpec("D", c, 0.5, pl, tau) for c in ("fopid", "lqr") + tuple(rbf) for pl, tau in CELLS_CD]
        else:
            raise ValueError(f"grid must be one of A, B, C, D; got {g!r}")
    return out


def _trace(log) -> dict:
    step = max(1, len(log.t) // 3000)  # figures need ~3000 points, not 30000
    return {"t": log.t[::step].tolist(), "pos": log.x[::step][:, [0, 2, 4]].tolist(),
            "ref": log.ref[::step, :3].tolist(), "u": log.u[::step].tolist()}


def _batch(specs, overrides, keep_log, queue, tag) -> List[Tuple[str, Dict[str, Any], Optional[dict]]]:
    """Run a list of specs as one batch (``fo_quad_sim.run.batch``); one result per spec."""
    from fo_quad_sim.run.batch import simulate_many

    progress = None
    if queue is not None:
        def progress(k, n):
            queue.put((tag, k, n))
    t0 = time.perf_counter()
    logs = simulate_many([sp.scenario(**overrides) for sp in specs], progress=progress)
    wall = round(time.perf_counter() - t0, 3)
    out = []
    for sp, log in zip(specs, logs):
        s = log.summary()
        s["wall_time"] = wall   # the batch's wall time (every run of it shared it)
        s["batch_runs"] = len(specs)
        s["grid"] = sp.grid
        out.append((sp.key, s, _trace(log) if keep_log else None))
    return out


def _scenario_batch(dicts, queue, tag) -> List[Dict[str, Any]]:
    """Run scenarios (as plain dicts, cheap to ship to a worker) as one batch; their summaries."""
    from fo_quad_sim.model.scenario import scenario_from_mapping
    from fo_quad_sim.run.batch import simulate_many

    progress = None
    if queue is not None:
        def progress(k, n):
            queue.put((tag, k, n))
    logs = simulate_many([scenario_from_mapping(d) for d in dicts], progress=progress)
    return [log.summary() for log in logs]


_batch.takes_progress = True   # (study.pool hands it a progress queue and its index)
_scenario_batch.takes_progress = True


#: Runs of 30 s one batch holds at most (each run's log is in memory until the batch ends).
MAX_BATCH_RUNS = 100


def run_scenarios(scs: Sequence[Scenario], *, jobs: int = 2, executor: str = "local", scheduler=None,
                  batch: int = MAX_BATCH_RUNS, progress: Optional[Callable[[int, int, str], None]] = None,
                  on_done: Optional[Callable[[List[int], List[Dict[str, Any]]], None]] = None,
                  skip: Iterable[int] = ()) -> List[Optional[Dict[str, Any]]]:
    """The summaries of ``scs``, stepped as batches on a local process pool or on Dask; each task
    is one batch.

    Parameters
    ----------
    scs : sequence of Scenario
        The runs.
    jobs : int
        Workers of the local pool (1: this process).
    executor : str
        ``local`` or ``dask``.
    scheduler : str or dask Client, optional
        The Dask scheduler's address, or a client (``executor="dask"``).
    batch : int
        Most runs one batch holds.
    progress : callable, optional
        ``progress(done, total, label)``: simulated steps summed over the batches.
    on_done : callable, optional
        ``on_done(indices, summaries)`` with each batch's runs as soon as the batch ends.
    skip : iterable of int
        Runs already known (a resumed study).  The batches are those of the whole list, and
        only those holding a run not in ``skip`` are flown (whole, so that each run is stepped
        beside the same runs as in an uninterrupted study).

    Returns
    -------
    list of dict or None
        Each run's summary (``SimLog.summary()``), in order; None for a run of ``skip`` whose
        batch was not flown.
    """
    idx = list(range(len(scs)))
    parts = chunks(idx, max(jobs if executor == "local" else 2, math.ceil(len(idx) / max(1, batch))))
    known = set(skip)
    parts = [p for p in parts if not known.issuperset(p)]
    tasks = [(_scenario_batch, ([scs[i].to_dict() for i in part],)) for part in parts]
    out: List[Optional[Dict[str, Any]]] = [None] * len(scs)
    steps: Dict[int, Tuple[int, int]] = {}
    per_run = int(round(scs[0].duration / scs[0].dt)) if scs else 0
    total = per_run * len(parts)
    finished = [0]

    def on_steps(tag, k, n):
        steps[tag] = (k, n)
        if progress:
            done = sum(v[0] for v in steps.values())
            progress(min(done, total - 1), total, f"{finished[0]}/{len(scs)} runs done")

    for i, res in run_tasks(tasks, jobs=jobs, executor=executor, scheduler=scheduler,
                             progress_steps=on_steps if progress else None):
        for j, s in zip(parts[i], res):
            out[j] = s
        if on_done:
            on_done(list(parts[i]), list(res))
        finished[0] += len(parts[i])
        steps[i] = (per_run, per_run)
        if progress:
            progress(min(sum(v[0] for v in steps.values()), total), total, f"{finished[0]}/{len(scs)} runs done")
    return out  # type: ignore[return-value]


def run_specs(specs: Sequence[RunSpec], *, jobs: int = 2, executor: str = "local", scheduler: Optional[str] = None,
              overrides: Optional[Dict[str, Any]] = None, keep_logs: bool = False,
              progress: Optional[Callable[[int, int, str], None]] = None, batches: Optional[int] = None,
              margin_controllers: Sequence[str] = ()):
    """Run ``specs``, and the delay margins of ``margin_controllers`` on the same workers.

    The runs are stepped together by the batched runner, split into ``batches`` batches that
    run in parallel.

    Parameters
    ----------
    specs : sequence of RunSpec
        The runs (:func:`grid_runs`, :func:`ensemble_specs`).
    jobs : int
        Workers of the local pool (1: this process).
    executor : str
        ``local`` (a process pool of ``jobs`` workers) or ``dask``.
    scheduler : str, optional
        The dask.distributed scheduler's address (or a client object).
    overrides : dict, optional
        Scenario fields set on every run (``duration``, say).
    keep_logs : bool
        Return each run's trace too.
    progress : callable, optional
        ``progress(done, total, label)``: simulated steps summed over the batches.
    batches : int, optional
        Number of batches (default: ``jobs``).
    margin_controllers : sequence of str
        Laws whose delay margin (:func:`~fo_quad_sim.study.margins.controller_margin`) is searched beside the runs.

    Returns
    -------
    tuple
        ``({key: summary}, {key: trace})``, and with ``margin_controllers`` a third item,
        ``{controller: margin summary}``.
    """
    from fo_quad_sim.study.margins import margin_summary

    overrides = dict(overrides or {})
    # Deduplicate: grid C's beta = 0.5 column and grid D's RBF-ADFOBC row are the same runs.
    same: Dict[tuple, List[RunSpec]] = {}
    for sp in specs:
        same.setdefault((sp.controller, sp.beta, sp.payload, sp.tau, sp.offset), []).append(sp)
    unique = [group[0] for group in same.values()]
    by_key = {group[0].key: group for group in same.values()}
    parts = chunks(unique, batches or (jobs if executor == "local" else 2)) if unique else []
    # Longest first (the batches, then RBF-ADFOBC's margin, the slowest search), so the workers finish together.
    slow_first = ("rbf_adfobc_stable", "rbf_adfobc", "fopid", "lqr")
    order = sorted(margin_controllers, key=lambda c: slow_first.index(c) if c in slow_first else len(slow_first))
    tasks = [(_batch, (p, overrides, keep_logs)) for p in parts] + [(margin_summary, (c,)) for c in order]
    results: Dict[str, Any] = {}
    traces: Dict[str, Any] = {}
    found: Dict[str, Any] = {}
    steps: Dict[int, Tuple[int, int]] = {}

    def on_steps(tag, k, n):
        steps[tag] = (k, n)
        if progress:
            done = sum(v[0] for v in steps.values())
            total = max(sum(v[1] for v in steps.values()), 1) * len(parts) // max(len(steps), 1)
            progress(min(done, total - 1), total, f"{len(results)}/{len(unique)} runs done")

    for i, out in run_tasks(tasks, jobs=jobs, executor=executor, scheduler=scheduler,
                             progress_steps=on_steps if progress else None):
        if i >= len(parts):
            found[order[i - len(parts)]] = out
            continue
        for key, s, trace in out:
            for sp in by_key[key]:
                results[sp.key] = dict(s, grid=sp.grid)
                if trace is not None:
                    traces[sp.key] = trace
    if progress:
        progress(1, 1, f"{len(unique)}/{len(unique)} runs done")
    if margin_controllers:
        return results, traces, {c: found[c] for c in margin_controllers}
    return results, traces


def ensemble_specs(n: int = 8, *, eps: float = 1e-9) -> List[RunSpec]:
    """Grid D again, each run started ``k * eps`` m off in x for k = 1..n-1 (k = 0 is grid D itself).

    Parameters
    ----------
    n : int
        Starts per run, grid D's own included.
    eps : float
        Step of the start offset [m].

    Returns
    -------
    list of RunSpec
        The ``n - 1`` shifted copies of every grid D run.
    """
    return [RunSpec(sp.grid, sp.controller, sp.beta, sp.payload, sp.tau, offset=k * eps)
            for sp in grid_runs("D") for k in range(1, n)]


def ensemble_summary(res: Dict[str, Any], n: int = 8, *, eps: float = 1e-9) -> Dict[str, Dict[str, Any]]:
    """Round-off sensitivity of grid D from the results of ``grid_runs("D") + ensemble_specs(n)``.

    A change of 1e-9 m is far below anything physical; how much it moves a run's RMSE
    says how many digits of that run's number mean anything.  Per grid-D key: the RMSEs
    (None = unstable), how many were unstable and the relative spread of the stable ones.
    """
    out = {}
    for sp in grid_runs("D"):
        keys = [sp.key] + [RunSpec(sp.grid, sp.controller, sp.beta, sp.payload, sp.tau, offset=k * eps).key
                           for k in range(1, n)]
        r = [res[k]["rmse"] for k in keys if k in res]
        ok = [v for v in r if v is not None]
        out[sp.key] = {"rmse": r, "unstable": len(r) - len(ok), "offset_m": eps,
                       "min": min(ok) if ok else None, "max": max(ok) if ok else None,
                       "spread": (max(ok) - min(ok)) / min(ok) if len(ok) > 1 else None}
    return out
