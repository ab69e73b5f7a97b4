"""The paper's grids A-D (Section 5), run as batches in parallel, and the delay margin.

The runs are stepped together by the batched runner (:mod:`fo_quad_sim.run.batch`): the grid is
split into a few batches that go to a process pool (``executor="local"``) or to a
dask.distributed cluster (``executor="dask"``).  Each run returns its metrics; figures
re-run nothing (the logs of the runs they need are returned with them).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Tuple

from fo_quad_sim.model.scenario import Scenario

__all__ = ["RunSpec", "grid_runs", "run_specs", "run_scenarios", "delay_margin", "scan_margin", "controller_margin",
           "START_YAW", "BETAS", "ensemble_specs", "ensemble_summary", "LAWS", "RBF_LAWS"]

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
    """The runs of the grids (A: payloads at tau 0; B: delays at payload 0; C: both; D: the
    baselines and RBF-ADFOBC); ``rbf``: the RBF-ADFOBC labels run (ours and ``stable``).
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


#: Runs of 30 s one batch holds at most (its logs take about 5 MB a run).
MAX_BATCH_RUNS = 100


def run_scenarios(scs: Sequence[Scenario], *, jobs: int = 2, executor: str = "local", scheduler=None,
                  batch: int = MAX_BATCH_RUNS, progress: Optional[Callable[[int, int, str], None]] = None,
                  on_done: Optional[Callable[[List[int], List[Dict[str, Any]]], None]] = None,
                  skip: Iterable[int] = ()) -> List[Optional[Dict[str, Any]]]:
    """The summaries of ``scs`` (in order), stepped as batches of up to ``batch`` runs on the local
    process pool (``jobs`` workers) or on Dask (``scheduler``); each task is one batch.
    ``progress(done, total, label)`` sees simulated steps summed over the batches;
    ``on_done(indices, summaries)`` gets each batch's runs as soon as the batch ends.

    ``skip``: runs already known (a resumed study).  The batches are those of the whole list,
    and only those holding a run not in ``skip`` are flown (whole, so that each run is stepped
    beside the same runs as in an uninterrupted study); the others' entries are None.
    """
    idx = list(range(len(scs)))
    parts = _chunks(idx, max(jobs if executor == "local" else 2, math.ceil(len(idx) / max(1, batch))))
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

    for i, res in _run_tasks(tasks, jobs=jobs, executor=executor, scheduler=scheduler,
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


def _chunks(items: Sequence[Any], n: int) -> List[List[Any]]:
    """``items`` in ``n`` nearly equal interleaved parts (each mixes every kind of run)."""
    n = max(1, min(n, len(items)))
    return [list(items[i::n]) for i in range(n)]


def _leave_with(pid: int) -> None:
    """In a worker (or the progress queue's server): leave as soon as process ``pid``, the study
    that started it, is gone, however it ended (a SIGKILL runs no clean-up of its own).
    """
    import threading

    def watch():
        try:
            fd = os.pidfd_open(pid)
        except (AttributeError, OSError):
            fd = None
        if fd is not None:
            import select

            select.select([fd], [], [])   # readable once the process has ended
        else:
            while True:
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    break
                except PermissionError:
                    pass
                time.sleep(0.5)
        os._exit(1)

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        os._exit(1)
    threading.Thread(target=watch, name="fo_quad-leave-with-parent", daemon=True).start()


def _end_pool(ex) -> None:
    """Stop a process pool at once: pending tasks cancelled, running workers terminated."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(5.0)


def _run_tasks(tasks, *, jobs: int, executor: str, scheduler, progress_steps=None):
    """Run ``tasks`` (pairs ``(fn, args)``); yield ``(index, result)`` as they end.

    A batch task (``fn is _batch``) gets a progress queue and its index appended to its
    arguments.  Local: one process pool for every task (workers from a fork server); dask:
    ``client.submit`` of each.
    """
    def full(i, fn, args, q):
        return args + (q, i) if fn in (_batch, _scenario_batch) else args

    if executor == "local":
        if jobs <= 1 or len(tasks) == 1:
            for i, (fn, args) in enumerate(tasks):
                q = _Relay(progress_steps, i) if progress_steps else None
                yield i, fn(*full(i, fn, args, q))
            return
        import multiprocessing as mp
        import queue as _queue
        import threading
        from concurrent.futures import ProcessPoolExecutor, as_completed

        # Workers come from a fork server (a clean process with the runner imported), never from
        # this process: a fork of a process with threads running (an rclpy context, a pool's own
        # manager thread mid-import) can hand a worker a lock no thread will release.
        from multiprocessing.managers import SyncManager

        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["fo_quad_sim.run.batch", "fo_quad_sim.study.sweep"])
        watch = (os.getpid(),)
        mgr = SyncManager(ctx=ctx)
        mgr.start(_leave_with, watch)
        with mgr:
            q = mgr.Queue() if progress_steps else None
            stop = threading.Event()
            th = None
            ex = ProcessPoolExecutor(min(jobs, len(tasks)), mp_context=ctx, initializer=_leave_with, initargs=watch)
            try:
                futs = {ex.submit(fn, *full(i, fn, args, q)): i for i, (fn, args) in enumerate(tasks)}
                if q is not None:   # after the workers are forked
                    def pump():
                        while not stop.is_set():
                            try:
                                tag, k, n = q.get(timeout=0.2)
                            except _queue.Empty:
                                continue
                            except (EOFError, OSError):
                                return
                            progress_steps(tag, k, n)
                    th = threading.Thread(target=pump, daemon=True)
                    th.start()
                for f in as_completed(futs):
                    yield futs[f], f.result()
                ex.shutdown(wait=True)
            except BaseException:
                # Ctrl-C, a failed task, a caller that stopped reading: a batch can run for
                # minutes, so the workers are ended now rather than left to finish it.
                _end_pool(ex)
                raise
            finally:
                stop.set()
                if th is not None:
                    th.join(1.0)
    elif executor == "dask":
        from distributed import Client
        from distributed import as_completed as das_completed

        if scheduler is None:
            raise ValueError("--executor dask needs --scheduler ADDRESS")
        client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
        try:
            futs = {client.submit(fn, *full(i, fn, args, None), pure=False): i for i, (fn, args) in enumerate(tasks)}
            for f in _dask_completed(client, futs, das_completed):
                try:
                    res = f.result()
                except Exception as exc:
                    from fo_quad_msgs.errors import GraphError

                    if type(exc).__name__ == "KilledWorker":   # dask gave up: each worker that ran it died
                        raise GraphError(f"dask: batch {futs[f] + 1} of {len(futs)} was lost: every worker that "
                                         f"ran it died ({str(exc)[:200]})") from None
                    raise
                yield futs[f], res
        finally:
            if client is not scheduler:
                client.close()
    else:
        raise ValueError(f"executor must be 'local' or 'dask', got {executor!r}")


#: Wall time without a finished batch after which a dask run says how many workers it has.
DASK_QUIET_S = 3.0


def _dask_completed(client, futs, das_completed):
    """The futures as they finish; while none finishes, every :data:`DASK_QUIET_S` with no
    worker on the scheduler, a line saying so (the batches of a lost worker go to another
    worker by themselves; with none left they wait, and this says what they wait for).
    """
    import sys

    ac = das_completed(list(futs))
    pending = len(futs)
    quiet_since, said = time.monotonic(), 0.0
    while pending:
        batch = ac.next_batch(block=False)
        if batch:
            for f in batch:
                pending -= 1
                yield f
            quiet_since = time.monotonic()
            continue
        time.sleep(0.05)
        now = time.monotonic()
        if now - quiet_since > DASK_QUIET_S and now - said > DASK_QUIET_S:
            said = now
            try:
                workers = len(client.scheduler_info().get("workers", {}))
            except Exception:   # the scheduler itself went away
                workers = None
            if not workers:
                where = getattr(client.scheduler, "address", "the scheduler")
                print(f"dask: {'no worker' if workers == 0 else 'no answer from the scheduler'} at {where}; "
                      f"{pending} of {len(futs)} batches wait for one "
                      f"(start one: dask worker {where}; Ctrl-C stops)", file=sys.stderr, flush=True)


class _Relay:
    """In-process stand-in for the progress queue."""

    def __init__(self, fn, tag):
        self.fn, self.tag = fn, tag

    def put(self, item):
        self.fn(*item)


def run_specs(specs: Sequence[RunSpec], *, jobs: int = 2, executor: str = "local", scheduler: Optional[str] = None,
              overrides: Optional[Dict[str, Any]] = None, keep_logs: bool = False,
              progress: Optional[Callable[[int, int, str], None]] = None, batches: Optional[int] = None,
              margin_controllers: Sequence[str] = ()):
    """Run ``specs``; return ``({key: summary}, {key: trace})``, or with ``margin_controllers``
    ``({key: summary}, {key: trace}, {controller: margin summary})``.

    The runs are stepped together by the batched runner, split into ``batches`` batches
    (default: ``jobs``) that run in parallel; the margin searches of ``margin_controllers``
    share the same workers.  ``executor``: ``local`` (a process pool of ``jobs`` workers;
    1 runs in this process) or ``dask`` (a dask.distributed ``Client`` on ``scheduler``, or
    a client object).  ``progress(done, total, label)`` sees simulated steps summed over
    the batches.
    """
    overrides = dict(overrides or {})
    # Deduplicate: grid C's beta = 0.5 column and grid D's RBF-ADFOBC row are the same runs.
    same: Dict[tuple, List[RunSpec]] = {}
    for sp in specs:
        same.setdefault((sp.controller, sp.beta, sp.payload, sp.tau, sp.offset), []).append(sp)
    unique = [group[0] for group in same.values()]
    by_key = {group[0].key: group for group in same.values()}
    parts = _chunks(unique, batches or (jobs if executor == "local" else 2)) if unique else []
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

    for i, out in _run_tasks(tasks, jobs=jobs, executor=executor, scheduler=scheduler,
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


def delay_margin(ok: Callable, *, resolution: float = 1e-3, hi: float = 0.5, probes: int = 1) -> Optional[float]:
    """Largest delay (a multiple of ``resolution``, at most ``hi``) with ``ok(tau)`` true.

    Assumes ``ok`` holds from 0 up to the margin and fails beyond.  With ``probes = 1``
    this is bisection on the integer multiples of ``resolution`` and ``ok`` takes one
    delay; with ``probes = P > 1``, ``ok`` takes a list of delays (evaluated together,
    e.g. as one batch) and each round splits the bracket into ``P + 1`` parts.  Returns
    None when ``ok(0)`` already fails.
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
                probes: int = 22) -> Tuple[Optional[float], List[Tuple[float, float]]]:
    """Delay margin that does not assume stability is monotone in the delay.

    Every multiple of ``scan`` on [0, ``hi``] is tried (``probes`` at a time: ``ok_many``
    takes a list of delays); the margin is the largest delay, on the ``resolution`` grid,
    below the *first* failing scan point, found by bisection between it and the scan point
    before it (none needed when ``scan`` is the resolution, the default: every delay tried).
    Returns ``(margin, failing)``: ``failing`` lists every run of failing scan points as
    ``(first, last)`` delays, so a controller that fails, recovers and fails again
    shows it.  A failure narrower than ``scan`` between two passing scan points can be
    missed; ``margin`` is None when tau = 0 already fails, ``hi`` when nothing failed.
    """
    per = int(round(scan / resolution))
    n_hi = int(round(hi / resolution))
    grid = list(range(0, n_hi + 1, per))
    if grid[-1] != n_hi:
        grid.append(n_hi)
    good: Dict[int, bool] = {}
    for i in range(0, len(grid), max(1, probes)):
        chunk = grid[i:i + max(1, probes)]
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


def controller_margin(controller: str, *, beta: float = 0.5, payload: float = 2.0, factor: float = 2.0,
                      resolution: float = 1e-3, hi: float = 0.5, probes: int = 22, scan: float = 1e-3,
                      log: Callable[[str], None] = lambda m: None, known_delay: bool = False):
    """Delay margin of a controller: the largest thrust-path delay below which every run is
    stable with an RMSE within ``factor`` of the run at tau = 0, found by :func:`scan_margin`
    (every ``scan`` seconds, default every 1 ms delay, then refined: stability is not monotone
    in the delay; LQR fails at 0.074 s and 0.079 s and holds at 0.075 s).  ``probes``
    delays are run per round as one batch.  ``known_delay`` (our RBF-ADFOBC variant only):
    each run's ``tau_hat`` is its true delay and the online estimate is off.  Returns
    ``(margin, rmse_at_zero, evaluations, failing)``, ``failing`` the intervals of failing scan points.
    """
    from fo_quad_sim.run.batch import simulate_many

    evals: Dict[float, float] = {}

    def run(taus):
        todo = [t for t in taus if t not in evals]
        def known(t):
            return {"gains": {"tau_hat": max(t, resolution / 10), "tau_estimation": False,
                              "tau_max": max(0.6, t)}} if known_delay else {}
        logs = simulate_many([RunSpec("margin", controller, beta, payload, t).scenario(**known(t)) for t in todo])
        for tau, lg in zip(todo, logs):
            r = lg.summary()
            evals[tau] = r["rmse"] if r["stable"] else math.inf
            log(f"  tau {tau:.3f} s: " + ("unstable" if not r["stable"] else f"RMSE {r['rmse']:.4f}"))

    run([0.0])
    base = evals[0.0]

    def ok_many(taus):
        run(list(taus))
        return [math.isfinite(evals[t]) and evals[t] <= factor * base for t in taus]

    m, failing = scan_margin(ok_many, resolution=resolution, hi=hi, scan=scan, probes=probes)
    return m, base, evals, failing


def ensemble_specs(n: int = 8, *, eps: float = 1e-9) -> List[RunSpec]:
    """Grid D again, each run started ``k * eps`` m off in x for k = 1..n-1 (k = 0 is grid D itself)."""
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


def margin_summary(controller: str) -> Dict[str, Any]:
    """``controller_margin`` at the defaults, as the report stores it (picklable task)."""
    t0 = time.perf_counter()
    m, base, evals, failing = controller_margin(controller)
    return {"margin": m, "rmse_tau0": base, "evaluations": len(evals), "failing": [list(f) for f in failing],
            "wall_time": round(time.perf_counter() - t0, 3)}


