"""Where a study's tasks run: a local process pool (workers from a fork server, gone with the
study however it ends) or a dask.distributed cluster; results come back as each task ends.
"""

from __future__ import annotations

import os
import time
from typing import Any, List, Sequence

__all__ = ["run_tasks", "chunks", "DASK_QUIET_S"]


def chunks(items: Sequence[Any], n: int) -> List[List[Any]]:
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


def run_tasks(tasks, *, jobs: int, executor: str, scheduler, progress_steps=None):
    """Run ``tasks`` (pairs ``(fn, args)``); yield ``(index, result)`` as they end.

    A task whose function has ``takes_progress`` set (a batch) gets a progress queue and its
    index appended to its arguments.  Local: one process pool for every task (workers from a fork server); dask:
    ``client.submit`` of each.
    """
    def full(i, fn, args, q):
        return args + (q, i) if getattr(fn, "takes_progress", False) else args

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
        ctx.set_forkserver_preload(["fo_quad_sim.run.batch", "fo_quad_sim.study.sweep",
                                   "fo_quad_sim.study.margins"])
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

