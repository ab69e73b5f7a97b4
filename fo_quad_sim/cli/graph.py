"""``fo-quad run``, ``soak`` and ``bench-graph``: the node graph, started and measured."""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import threading
import time
from typing import Any, Dict, List, Optional

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.contract import NODES
from fo_quad_msgs.spawn import allowed_cpus, cpu_plan, cpu_seconds, describe_plan
from fo_quad_sim.cli.common import check_output, format_summary, scenario_from_args, strict_json
from fo_quad_sim.cli.progress import Bar, wanted


def _default_bag(sc) -> str:

    return os.path.join("bags", time.strftime("%Y%m%d-%H%M%S") + f"-{sc.controller}")


def _stepping_rtf(sc, live: bool, pin: str = "auto") -> tuple:
    """One lockstep run over processes: its real-time factor (plant's first to last step) and,
    with ``live``, the share of the odometry a client subscribed to every topic received.
    """
    import shutil
    import socket
    import tempfile

    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.offline.analysis import read_run

    tmp = tempfile.mkdtemp(prefix="fo_quad_bench_")
    client = None
    try:
        port = None
        if live:
            from fo_quad_sim.offline.foxglove_client import LiveClient

            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
            client = LiveClient(f"ws://127.0.0.1:{port}", keep=False).start()
        res = run_graph(sc, bag=f"{tmp}/bag", foxglove=port, pin=pin)
        if res.error:
            raise RuntimeError(res.error)
        run = read_run(f"{tmp}/bag")
        rtf = sc.duration / float(run.plant_status.get("wall_s") or res.wall_time)
        got = None
        if client is not None:
            client.wait_closed(10.0)
            got = client.counts.get("/odom", 0) / max(1, len(run.t))
        return rtf, got
    finally:
        if client is not None:
            client.stop()
        shutil.rmtree(tmp, ignore_errors=True)


def _bench_live(args, sc, out) -> int:
    """``bench-graph --foxglove PAIRS``: the live view's cost on lockstep (target: at most 10 %)."""
    import statistics

    pairs = []
    with Bar(2 * args.foxglove, "live view on/off", unit="run", enabled=wanted(args)) as bar:
        for i in range(args.foxglove):
            # Alternate which goes first: a machine that gets busier during the bench loads both.
            order = (False, True) if i % 2 == 0 else (True, False)
            r = {}
            for live in order:
                r[live] = _stepping_rtf(sc, live, _pin(args))
                bar.to(2 * i + len(r))
            pairs.append({"off_rtf": round(r[False][0], 3), "on_rtf": round(r[True][0], 3),
                          "client_got": round(r[True][1], 4)})
    ratios = [p["on_rtf"] / p["off_rtf"] for p in pairs]
    out.update(pairs=pairs, median_on_over_off=round(statistics.median(ratios), 3),
               slowdown=round(1.0 - statistics.median(ratios), 3))
    if args.json:
        print(strict_json(out))
    else:
        print(f"lockstep at {out['control_rate_hz']} Hz over separate processes, {args.duration:g} s simulated, "
              "recorder on; live view on = fo-quad run --foxglove with a client subscribed to every topic")
        for i, p in enumerate(pairs):
            print(f"  pair {i + 1}: off {p['off_rtf']:.3f}x  on {p['on_rtf']:.3f}x  "
                  f"(client received {100 * p['client_got']:.1f} % of the odometry)")
        print(f"on / off (median of {len(pairs)}): {out['median_on_over_off']:.3f} -> slowdown "
              f"{100 * out['slowdown']:.1f} % (target <= 10 %)")
    return 0


def _pin(args) -> str:
    """The ``--pin`` of a bench command (``fo-quad bench`` calls bench-graph without one: auto)."""
    return getattr(args, "pin", "auto")


def _bench_gains(args) -> Dict[str, Any]:
    """``bench-graph --set FIELD=VALUE ...``: the gains of ``--controller`` (the scenario checks them)."""
    from fo_quad_msgs.yamlio import load_yaml

    gains: Dict[str, Any] = {}
    for item in getattr(args, "sets", None) or []:
        key, sep, text = item.partition("=")
        if not sep or not key or "." in key:
            raise ConfigError(f"--set takes FIELD=VALUE, a field of {args.controller}'s config, got {item!r}")
        gains[key] = load_yaml(text, f"--set {item!r}")
    return gains


def _bench_realtime(args, out) -> int:
    """``bench-graph --realtime RUNS``: realtime runs against lockstep at their effective delay.

    Each realtime run (separate processes, recorder on) gives ``fo-quad analyze``'s effective
    thrust delay (tau plus the measured command age, p50); a lockstep run with that delay, to
    the plant step, flies the comparison.  Target: RMSE within 5 %.
    """
    import shutil
    import statistics
    import tempfile

    import numpy as np

    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.model.scenario import Scenario
    from fo_quad_sim.offline.analysis import analyze
    from fo_quad_sim.run.runner import simulate

    sc = Scenario(controller=args.controller, duration=args.duration, payload=2.0, tau=0.05,
                  initial_yaw=float(np.pi), control_dt=args.control_dt, gains=_bench_gains(args))
    rows = []
    with Bar(args.realtime, "realtime runs", unit="run", enabled=wanted(args)) as bar:
        for i in range(args.realtime):
            tmp = tempfile.mkdtemp(prefix="fo_quad_bench_rt_")
            try:
                res = run_graph(sc, bag=f"{tmp}/bag", mode="realtime", pin=_pin(args))
                row: Dict[str, Any] = {"ok": res.ok, "error": res.error or None}
                if res.ok:
                    a = analyze(f"{tmp}/bag")
                    rt = a["realtime"]
                    eff = round(rt["effective_delay_s"]["thrust"]["p50"] / sc.dt) * sc.dt
                    lock = simulate(sc.with_(tau=round(eff, 9))).summary()
                    row.update(rmse=a["rmse"], lockstep_rmse=lock["rmse"], effective_delay_s=round(eff, 6),
                               torque_age_p99_s=rt["command_age_s"]["torque"]["p99"],
                               deadline_misses=rt["deadline_misses"],
                               ratio=None if not lock["rmse"] else round(a["rmse"] / lock["rmse"], 4))
                rows.append(row)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            bar.to(i + 1)
    ratios = [r["ratio"] for r in rows if r.get("ratio")]
    out.update(mode="realtime", control_dt=sc.control_dt, controller=sc.controller, gains=dict(sc.gains), runs=rows,
               median_ratio=round(statistics.median(ratios), 4) if ratios else None,
               within_5_percent=sum(1 for q in ratios if abs(q - 1.0) <= 0.05))
    if args.json:
        print(strict_json(out))
    else:
        with_gains = "".join(f" {k}={v}" for k, v in sc.gains.items())
        print(f"realtime at {1 / sc.control_dt:g} Hz over separate processes, {sc.controller}{with_gains}, payload 2, "
              f"tau 0.05 s, yaw pi, {args.duration:g} s; lockstep at the effective thrust delay (p50)")
        for i, r in enumerate(rows):
            if not r["ok"]:
                print(f"  run {i + 1}: failed: {r['error']}")
                continue
            print(f"  run {i + 1}: RMSE {r['rmse']:.4f} m, lockstep at {1e3 * r['effective_delay_s']:.0f} ms "
                  f"{r['lockstep_rmse']:.4f} m, ratio {r['ratio']:.3f}; torque commands "
                  f"{1e3 * r['torque_age_p99_s']:.0f} ms old at p99, {r['deadline_misses']} deadline misses")
        print(f"within 5 % of lockstep: {out['within_5_percent']} of {len(rows)} runs "
              f"(median ratio {out['median_ratio']})")
    return 0 if rows and all(r["ok"] for r in rows) else 1


def _check_free_port(port: int) -> None:
    """``--foxglove PORT``: a port in 1..65535 that nothing listens on, else ConfigError."""
    import socket

    if not 1 <= port <= 65535:
        raise ConfigError(f"--foxglove must be a port in 1..65535, got {port}")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)   # as servers bind: TIME_WAIT is no obstacle
        try:
            s.bind(("127.0.0.1", port))
        except OSError as exc:
            raise ConfigError(f"--foxglove {port}: cannot listen on 127.0.0.1:{port} ({exc.strerror}); "
                              "choose another port") from exc


def external_nodes(args: argparse.Namespace) -> Dict[str, List[str]]:
    """``--attitude-node`` / ``--position-node``: loop -> the command (argv) of the user's node."""
    import shlex

    out: Dict[str, List[str]] = {}
    for flag, loop in (("attitude_node", "attitude_controller"), ("position_node", "position_controller")):
        cmd = getattr(args, flag, None)
        if cmd is None:
            continue
        opt = "--" + flag.replace("_", "-")
        try:
            argv = shlex.split(cmd)
        except ValueError as exc:
            raise ConfigError(f"{opt} {cmd!r}: {exc}") from None
        if not argv:
            raise ConfigError(f"{opt} needs a command, got {cmd!r}")
        if shutil.which(argv[0]) is None:
            raise ConfigError(f"{opt}: {argv[0]!r} is not an executable file or a command on PATH")
        if args.compose:
            raise ConfigError(f"{opt} runs your node as a process of its own: it does not go with --compose")
        out[loop] = argv
    return out


def cmd_run(args: argparse.Namespace) -> int:
    """Run ``fo-quad run``: graph, bag, analysis.  Exit 0 done, 1 graph error, 3 unstable."""
    from fo_quad_sim.launch.bringup import DomainLease, run_graph, shell_record
    from fo_quad_sim.offline.analysis import BagError, analyze

    sc = scenario_from_args(args)
    from fo_quad_msgs.contract import LOCKSTEP_TIMEOUT as TIMEOUT

    if not (isinstance(args.timeout, float) and TIMEOUT.contains(args.timeout)):
        raise ConfigError(f"--timeout must be {TIMEOUT.range_text()} s (lockstep: wall time to wait for a command), "
                          f"got {args.timeout!r}")
    external = external_nodes(args)
    plan = cpu_plan(args.pin, NODES) if not args.compose else {}
    if args.bag is not None and not args.bag.strip():
        raise ConfigError(f"--bag {args.bag!r} is empty: give the bag's folder, or leave --bag out for "
                          "bags/<date>-<time>-<controller>")
    bag = args.bag or _default_bag(sc)
    if os.path.exists(bag):
        raise ConfigError(f"--bag {bag!r} already exists; choose a new directory")
    check_output(bag, "--bag", folder=True)
    check_output(args.logs, "--logs", folder=True)
    if args.foxglove is not None:
        _check_free_port(args.foxglove)
    if not args.json:
        print(f"fo-quad run: {sc.controller}, payload {sc.payload:g}, tau {sc.tau:g} s, "
              f"{sc.duration:g} s simulated -> {bag}", file=sys.stderr, flush=True)
        if plan:
            print(f"node processes: {describe_plan(plan)} (--pin {args.pin})", file=sys.stderr, flush=True)
        if args.foxglove is not None:
            print(f"live view: ws://127.0.0.1:{args.foxglove} (Foxglove or Lichtblick: Open connection -> "
                  "Foxglove WebSocket; layout config/foxglove/fo_quad.json)", file=sys.stderr, flush=True)
    with DomainLease() as lease, shell_record(lease.domain, bag):
        if not args.json:
            print(f"graph on ROS_DOMAIN_ID {lease.domain}" + (f" ({lease.moved})" if lease.moved else "")
                  + f": fo-quad swap from this shell finds it; elsewhere export ROS_DOMAIN_ID={lease.domain}",
                  file=sys.stderr, flush=True)
        with Bar(sc.duration, f"run {sc.controller}", enabled=wanted(args) and not args.compose) as bar:
            res = run_graph(sc, bag=bag, compose=args.compose, mode=args.mode, timeout=args.timeout,
                            log_dir=args.logs, progress=bar.to if bar.enabled else False, foxglove=args.foxglove,
                            pin=args.pin, external=external, domain=lease)
            if not res.error:
                bar.to(sc.duration)
    if res.error and res.log_dir and not args.logs and not args.json:
        print(f"  node logs kept in {res.log_dir}", file=sys.stderr)
    if res.refused:
        # nothing ran: the node's own words, not an analysis of an empty bag
        if args.json:
            print(strict_json({"bag": bag, "codes": res.codes, "error": res.error, "refused": res.refused}))
        print(f"fo-quad run: the graph did not start, {' and '.join(res.refused)} refused "
              f"{'its' if len(res.refused) == 1 else 'their'} parameters: {res.error}", file=sys.stderr)
        return 2
    summary: Dict[str, Any] = {"bag": bag, "wall_time": round(res.wall_time, 3),
                               "codes": res.codes, "error": res.error or None, "cpus": res.cpus}
    try:
        summary.update(analyze(bag))
    except BagError as exc:
        summary.update({"stable": False, "rmse": None, "u_rms": [None] * 4, "analysis_error": str(exc)})
    # (the scenario's duration over the wall time: none for a run that stopped short)
    summary["real_time_factor"] = round(sc.duration / res.wall_time, 3) if res.wall_time and summary.get(
        "stable") and not res.error and not summary.get("interrupted") else None
    if args.json:
        print(strict_json(summary))
    else:
        s = dict(summary)
        for k in ("controller", "beta", "payload", "tau", "duration"):
            if s.get(k) is None:
                s[k] = getattr(sc, k)
        print(format_summary(s, show_clips=False))
        from fo_quad_sim.offline.analysis import format_realtime

        if format_realtime(s):
            print(format_realtime(s))
        print(f"bag         {bag}")
        rtf = summary["real_time_factor"]
        print(f"wall time   {res.wall_time:.2f} s (real-time factor "
              f"{rtf if rtf is not None else 'n/a: the run did not reach its end'})")
        if res.error:
            print(f"graph       {res.error}")
    if res.error and res.error != "interrupted":
        return 3 if "unstable" in res.error else 1
    if res.error == "interrupted":
        return 130
    return 0 if summary.get("stable") else 3


def _rss_kib(pid: int) -> Optional[int]:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def thread_switches(pid: int) -> Optional[Dict[int, int]]:
    """Context switches so far, voluntary and not, of each thread of process ``pid``
    (``/proc/PID/task/TID/status``), by thread id; None when the process is gone.
    """
    out: Dict[int, int] = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/status") as fh:
                out[int(tid)] = sum(int(line.split()[1]) for line in fh
                                    if line.startswith(("voluntary_ctxt_switches:", "nonvoluntary_ctxt_switches:")))
        except (OSError, ValueError, IndexError):
            continue   # a thread that ended between the listing and the read
    return out or None


#: How often :class:`SteppingCpu` reads the threads' context switches [s] (each reading opens
#: every thread's status file, a few dozen files, so less often than the CPU times).
SWITCHES_EVERY_S = 0.25


class SteppingCpu:
    """Each node process's CPU while the plant steps, in % of one core: its CPU time from the
    plant's log saying ``starting:`` to its saying ``done:`` (read every 20 ms, the last
    reading with every process alive), over the wall time between the two readings.  Also
    each process's context switches a second from ``starting:`` to ``done:`` (every thread,
    read every :data:`SWITCHES_EVERY_S` and at ``done:``): :meth:`switch_rates`.

    ``on_start`` is :func:`~fo_quad_sim.launch.bringup.run_graph`'s hook (with ``log_dir``);
    :meth:`result` is None when the run never got from one line to the other.
    """

    def __init__(self, log_dir: str):
        self.log = os.path.join(log_dir, "plant.log")
        self.stop = threading.Event()
        self.marks: List[tuple] = []
        self.switch_marks: List[tuple] = []
        self.thread = None

    def on_start(self, procs) -> None:  # noqa: D102
        self.thread = threading.Thread(target=self._watch, args=(dict(procs),), daemon=True)
        self.thread.start()

    def _watch(self, procs) -> None:
        pos, text = 0, ""

        def said(line: str) -> bool:
            nonlocal pos, text
            try:
                with open(self.log, "rb") as fh:
                    fh.seek(pos)
                    new = fh.read()
            except OSError:
                return False
            pos += len(new)
            text = text[-100:] + new.decode("utf-8", "replace")
            return line in text

        def sample(count=cpu_seconds):
            return time.monotonic(), {n: count(p.pid) for n, p in procs.items()}

        while not said("starting:"):
            if procs["plant"].poll() is not None or self.stop.wait(0.005):
                return
        self.marks = [sample()]
        # switches: each reading adds every thread's switches since the one before, so a thread
        # that ends (a node tearing down at the end) takes nothing out of what was counted
        t_sw, last = sample(thread_switches)
        counted = {n: 0 for n in procs}
        self.switch_marks = [(t_sw, dict(counted))]
        text = text[text.index("starting:"):]
        while True:
            done = said("done:") or procs["plant"].poll() is not None or self.stop.is_set()
            now = sample()
            if all(v is not None for v in now[1].values()):
                self.marks[1:] = [now]   # the last reading with every process still there
            if done or now[0] - t_sw >= SWITCHES_EVERY_S:
                t_new, cur = sample(thread_switches)
                if all(v is not None for v in (*cur.values(), *last.values())):
                    for n, threads in cur.items():
                        counted[n] += sum(max(0, c - last[n].get(tid, 0)) for tid, c in threads.items())
                    t_sw, last = t_new, cur
                    self.switch_marks[1:] = [(t_sw, dict(counted))]
            if done or self.stop.wait(0.02):
                return

    def result(self) -> Optional[Dict[str, float]]:  # noqa: D102
        self.stop.set()
        if self.thread is not None:
            self.thread.join(timeout=5.0)
        if len(self.marks) < 2:
            return None
        (t0, a), (t1, b) = self.marks
        out = {n: round(100.0 * (b[n] - a[n]) / (t1 - t0), 1) for n in a
               if a[n] is not None and b.get(n) is not None}
        out["total"] = round(sum(out.values()), 1)
        return out

    def switch_rates(self) -> Optional[Dict[str, float]]:
        """Each process's context switches a second while the plant stepped, and their sum
        (call after :meth:`result`); None without two readings.
        """
        if len(self.switch_marks) < 2:
            return None
        (t0, a), (t1, b) = self.switch_marks
        out = {n: (b[n] - a[n]) / (t1 - t0) for n in a}
        out["total"] = sum(out.values())
        return out


def cmd_soak(args: argparse.Namespace) -> int:
    """Long lockstep run with the recorder: RSS of every process at start and end, dropped steps."""
    import tempfile

    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.model.scenario import Scenario
    from fo_quad_sim.offline.analysis import read_run

    # The helix climbs 0.2 m/s: past 500 s it leaves the default 100 m bound by design, so the bound
    # follows the reference (a soak is about the plumbing, not about a 100 m box).
    sc = Scenario(controller=args.controller, duration=args.duration,
                  divergence_bound=max(100.0, 0.2 * args.duration + 100.0))
    tmp = tempfile.mkdtemp(prefix="fo_quad_soak_")
    samples: Dict[str, list] = {}
    stop = threading.Event()

    def on_start(procs):
        def sample():
            time.sleep(3.0)  # past start-up
            while not stop.is_set():
                for name, p in procs.items():
                    r = _rss_kib(p.pid)
                    if r is not None:
                        samples.setdefault(name, []).append(r)
                stop.wait(2.0)
        threading.Thread(target=sample, daemon=True).start()

    with Bar(sc.duration, f"soak {sc.controller}", enabled=wanted(args)) as bar:
        res = run_graph(sc, bag=f"{tmp}/bag", log_dir=f"{tmp}/logs", on_start=on_start,
                        progress=bar.to if bar.enabled else False)
        if not res.error:
            bar.to(sc.duration)
    stop.set()
    run = read_run(f"{tmp}/bag")
    steps = int(round(sc.duration / sc.control_dt))
    from fo_quad_msgs.contract import STREAM_TOPICS
    per_step = {"/" + t.lstrip("/") for t in STREAM_TOPICS}   # one message a step each (not derived topics)
    out = {"duration": sc.duration, "steps_expected": steps, "steps_in_bag": int(len(run.t)),
           "dropped": {t: steps - c for t, c in run.counts.items() if t in per_step},
           "rss_kib": {n: {"start": v[0], "end": v[-1], "max": max(v)} for n, v in samples.items() if v},
           "wall_s": round(res.wall_time, 1), "error": res.error or None, "bag": f"{tmp}/bag"}
    if args.json:
        print(strict_json(out))
    else:
        print(f"soak: {sc.duration:g} s simulated in {res.wall_time:.0f} s wall; steps in bag "
              f"{out['steps_in_bag']}/{steps}; dropped per topic: {out['dropped']}")
        for n, r in out["rss_kib"].items():
            print(f"  {n:20s} RSS start {r['start'] / 1024:7.1f} MiB  end {r['end'] / 1024:7.1f} MiB  "
                  f"max {r['max'] / 1024:7.1f} MiB")
        if res.error:
            print(f"  error: {res.error}")
    return 0 if not res.error and all(v == 0 for v in out["dropped"].values()) else 1


def _bench_round(args: argparse.Namespace, sc) -> Dict[str, Any]:
    """One round of ``bench-graph``: the graph over processes, composed and composed over DDS,
    and (unless ``--no-floor``) the floors, each measured next to the run it is compared with:
    the two-process ping-pong right before and right after the run over processes (their mean
    is its floor; this machine's speed moves by tens of percent within a minute, and their
    ratio, ``floor.drift``, says how much it moved across that run), the one-process floor
    right after the composed runs, then the graph-shaped floor.
    """
    import shutil
    import tempfile

    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.offline.analysis import read_run

    floors = not args.no_floor
    if floors:
        from fo_quad_sim.ros.pingpong import floor_of, graph_shaped_floor, one_process_message_cost, \
            two_process_round_trips
    out: Dict[str, Any] = {}
    # The floors are placed as the graph is: when its node processes are pinned, the ping-pong's
    # two processes each get a CPU of their own (the fastest two processes can go; unplaced, it
    # measured about a tenth slower here) and the shaped floor's stand-ins the CPUs of their nodes.
    plan = cpu_plan(_pin(args), NODES)
    cpus = allowed_cpus()
    pair = (frozenset({cpus[0]}), frozenset({cpus[1]})) if plan and len(cpus) >= 2 else None
    round_trips = [two_process_round_trips(3.0, cpus=pair)] if floors else []
    # composed: streams intra-process (what --compose does); composed_dds: the same one
    # process with every message over DDS, as before the bus
    for label, compose, intra in (("processes", False, None), ("composed", True, True),
                                  ("composed_dds", True, False)):
        tmp = tempfile.mkdtemp(prefix="fo_quad_bench_")
        try:
            # over processes: where the CPU goes while the plant steps
            cpu = None if compose else SteppingCpu(f"{tmp}/logs")
            res = run_graph(sc, bag=f"{tmp}/bag", compose=compose, intra_process=intra, pin=_pin(args),
                            **({} if cpu is None else {"log_dir": f"{tmp}/logs", "on_start": cpu.on_start}))
            if cpu is not None:
                shares = cpu.result()
                if shares is not None:
                    out["processes_cpu_percent"] = shares
            if res.error:
                raise RuntimeError(f"{label}: {res.error}")
            stepping = float(read_run(f"{tmp}/bag").plant_status.get("wall_s") or res.wall_time)
            out[f"{label}_wall_s"] = round(stepping, 3)
            out[f"{label}_total_wall_s"] = round(res.wall_time, 3)
            out[f"{label}_real_time_factor"] = round(args.duration / stepping, 3)
            if label == "processes" and "processes_cpu_percent" in out:
                # CPU a step: a share of one core over the steps made in each second
                steps_per_s = args.duration / sc.control_dt / stepping
                out["processes_cpu_us_per_step"] = us = {n: round(v / 100.0 / steps_per_s * 1e6, 1)
                                                         for n, v in out["processes_cpu_percent"].items()}
                # what the machine's cores allow at that cost, were every step's work spread over them
                if us["total"] > 0:
                    out["processes_cpu_bound_real_time_factor"] = round(
                        (os.cpu_count() or 1) / (us["total"] * 1e-6) * sc.control_dt, 3)
                # wake-ups a step: a count, which moves far less with the machine's speed than CPU time
                rates = cpu.switch_rates()
                if rates:
                    out["processes_switches_per_step"] = {n: round(v / steps_per_s, 1) for n, v in rates.items()}
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        if label == "processes" and floors:
            round_trips.append(two_process_round_trips(3.0, cpus=pair))
    out["composed_over_processes"] = round(out["composed_real_time_factor"] / out["processes_real_time_factor"], 3)
    if floors:
        # The bare rclpy floor on this machine, now, with the graph's message types, QoS and
        # executor: what the graph's plumbing could reach, and how close it comes.
        before, after = round_trips
        fl = floor_of((before + after) / 2.0, one_process_message_cost(3.0), sc.control_dt)
        fl.update(round_trips_per_s_before=round(before, 1), round_trips_per_s_after=round(after, 1),
                  drift=round(after / before, 3), placed=pair is not None)
        out["floor"] = fl
        out["processes_of_floor"] = round(out["processes_real_time_factor"] / fl["processes_floor_real_time_factor"], 3)
        out["composed_of_floor"] = round(out["composed_real_time_factor"] / fl["composed_floor_real_time_factor"], 3)
        if "processes_cpu_bound_real_time_factor" in out:
            out["processes_cpu_bound_of_floor"] = round(out["processes_cpu_bound_real_time_factor"]
                                                        / fl["processes_floor_real_time_factor"], 3)
        out["composed_dds_of_floor"] = round(out["composed_dds_real_time_factor"]
                                             / fl["composed_floor_real_time_factor"], 3)
        # The same five processes, topics, fan-out and message bytes with nothing computed: the
        # floor of this graph's shape (the ping-pong above has one reader per message, the graph
        # up to four, and two more processes on the same two cores).
        stats: Dict[str, float] = {}
        shaped = graph_shaped_floor(seconds=3.0, stats=stats,
                                    cpus={r: plan[n] for r, n in SHAPE_ROLE_NODE.items() if n in plan})
        out["shaped_floor_steps_per_s"] = round(shaped, 1)
        out["shaped_floor_real_time_factor"] = round(shaped * sc.control_dt, 3)
        out["processes_of_shaped_floor"] = round(out["processes_real_time_factor"] / (shaped * sc.control_dt), 3)
        if "cpu_us_per_step" in stats:
            # what moving a step's messages costs; the graph's CPU a step beyond it is the nodes' own work
            out["shaped_floor_cpu_us_per_step"] = stats["cpu_us_per_step"]
        if "cpu_us_per_step_by_role" in stats:
            # the same for each process, under the name of the node it stands in for
            out["shaped_floor_cpu_us_per_step_by_node"] = {SHAPE_ROLE_NODE[r]: v for r, v in
                                                            stats["cpu_us_per_step_by_role"].items()}
            mine = own_work_by_node(out)
            if mine:
                out["processes_own_work_us_per_step"] = mine
    return out


#: the node each process of the graph-shaped floor stands in for (its role in ``pingpong.SHAPE``)
SHAPE_ROLE_NODE = {"plant": "plant", "reference": "reference", "position": "position_controller",
                   "attitude": "attitude_controller", "recorder": "recorder"}


def own_work_by_node(out: Dict[str, Any]) -> Dict[str, float]:
    """Each node's CPU a step in the graph less that of the process standing in for it in the
    graph-shaped floor (which moves the same messages and computes nothing): the node's own
    work, an estimate (the two ran at different step rates).  Empty without both readings.
    """
    graph_us = out.get("processes_cpu_us_per_step", {})
    floor_us = out.get("shaped_floor_cpu_us_per_step_by_node", {})
    return {n: round(graph_us[n] - v, 1) for n, v in floor_us.items() if n in graph_us}


#: a ping-pong after the run over processes this many times faster or slower than the one before
#: it gets a note under the ratios
DRIFT_WARN = 1.25


def _print_rounds(rounds: List[Dict[str, Any]]) -> None:
    """One line per round: real-time factors and, with the floors, the ratios of that round."""
    floors = "floor" in rounds[0]
    head = f"{'round':>5s} {'processes':>9s} {'composed':>8s} {'over DDS':>8s}"
    if floors:
        head += (f" {'pp floor':>8s} {'drift':>5s} {'proc/floor':>10s} {'comp/floor':>10s} {'shaped':>6s} "
                 f"{'proc/shaped':>11s}")
    print(head)
    for i, r in enumerate(rounds, 1):
        line = (f"{i:5d} {r['processes_real_time_factor']:8.2f}x {r['composed_real_time_factor']:7.2f}x "
                f"{r['composed_dds_real_time_factor']:7.2f}x")
        if floors:
            line += (f" {r['floor']['processes_floor_real_time_factor']:7.2f}x {r['floor']['drift']:5.2f}"
                     f" {r['processes_of_floor']:10.2f} "
                     f"{r['composed_of_floor']:10.2f} {r['shaped_floor_real_time_factor']:5.2f}x "
                     f"{r['processes_of_shaped_floor']:11.2f}")
        print(line)


def _median_round(rounds: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Every number of the rounds as its median (a ratio: the median of the rounds' ratios,
    each taken within its round, so that a machine that drifts between rounds moves both sides).
    """
    import statistics

    def med(values):
        if isinstance(values[0], dict):
            return each(values)
        m = statistics.median(values)
        return round(m, 3) if isinstance(m, float) else m

    def each(dicts):   # a key some rounds lack (a CPU share not measured): the median of the others
        keys = list(dict.fromkeys(k for d in dicts for k in d))
        return {k: med([d[k] for d in dicts if k in d]) for k in keys}

    return each(rounds)


def cmd_bench_graph(args: argparse.Namespace) -> int:
    """Lockstep real-time factor of the graph, separate processes and composed, recorder on."""
    from fo_quad_sim.model.scenario import Scenario

    # The helix climbs 0.2 m/s: past 500 s it leaves the default 100 m bound by design, so the bound
    # follows the reference (a soak is about the plumbing, not about a 100 m box).
    sc = Scenario(controller=args.controller, duration=args.duration, gains=_bench_gains(args),
                  divergence_bound=max(100.0, 0.2 * args.duration + 100.0))
    out: Dict[str, Any] = {"duration": args.duration, "control_rate_hz": round(1.0 / sc.control_dt)}
    # where the node processes run (a bad --pin fails here, before any run)
    out["cpus"] = {n: sorted(c) for n, c in cpu_plan(_pin(args), NODES).items()}
    for flag, what in (("foxglove", "PAIRS of runs"), ("realtime", "RUNS")):
        n = getattr(args, flag, None)
        if n is not None and not 1 <= n <= 1000:
            raise ConfigError(f"--{flag} takes {what}: a whole number in 1..1000, got {n}")
    if args.foxglove is not None and args.realtime is not None:
        raise ConfigError("--foxglove and --realtime are two different benchmarks: give one")
    if args.foxglove is not None:
        return _bench_live(args, sc, out)
    if args.realtime is not None:
        return _bench_realtime(args, out)
    repeat = getattr(args, "repeat", 1)
    if repeat < 1:
        raise ConfigError(f"--repeat must be at least 1, got {repeat}")
    rounds = []
    for i in range(repeat):
        if repeat > 1 and not args.json:
            print(f"round {i + 1} of {repeat} ...", file=sys.stderr, flush=True)
        rounds.append(_bench_round(args, sc))
    out.update(_median_round(rounds))
    out["targets"] = _targets(out, rounds)
    if repeat > 1:
        out["rounds"] = rounds
    if args.json:
        print(strict_json(out))
    else:
        if repeat > 1:
            _print_rounds(rounds)
        print(f"lockstep at {out['control_rate_hz']} Hz, {args.duration:g} s simulated, recorder on "
              "(wall time from the plant's first to last step; start-up excluded)"
              + (f"; medians of {repeat} rounds" if repeat > 1 else ""))
        print(f"separate processes: {out['processes_wall_s']:.2f} s wall, real-time factor "
              f"{out['processes_real_time_factor']:.2f}x")
        print(f"  node processes: {describe_plan(out['cpus'])} (--pin {_pin(args)})")
        print(f"composed:           {out['composed_wall_s']:.2f} s wall, real-time factor "
              f"{out['composed_real_time_factor']:.2f}x (streams intra-process, as --compose runs)")
        print(f"composed over DDS:  {out['composed_dds_wall_s']:.2f} s wall, real-time factor "
              f"{out['composed_dds_real_time_factor']:.2f}x (FO_QUAD_INTRA_PROCESS=0)")
        print(f"composed / processes: {out['composed_over_processes']:.2f}")
        cpu = out.get("processes_cpu_percent")
        if cpu:
            us = out.get("processes_cpu_us_per_step", {})
            nodes = ", ".join(f"{n} {v:.0f} %" + (f" ({us[n]:.0f} us a step)" if n in us else "")
                              for n, v in sorted(cpu.items(), key=lambda kv: -kv[1]) if n != "total")
            print(f"CPU while stepping, separate processes (% of one core): {nodes}; together {cpu['total']:.0f} % "
                  f"of this machine's {100 * (os.cpu_count() or 1)} %")
            if "processes_cpu_bound_real_time_factor" in out:
                bound = out["processes_cpu_bound_real_time_factor"]
                of = out.get("processes_cpu_bound_of_floor")
                print(f"CPU bound: at {us['total']:.0f} us of CPU a step, {os.cpu_count() or 1} cores allow at most "
                      f"RTF {bound:.2f}x over processes" + (f" ({of:.2f} of the floor below)" if of is not None else "")
                      + ", were every step's work spread evenly over them")
        sw = out.get("processes_switches_per_step")
        if sw:
            nodes = ", ".join(f"{n} {v:.1f}" for n, v in sorted(sw.items(), key=lambda kv: -kv[1]) if n != "total")
            print(f"context switches a step, separate processes (every thread; a count of wake-ups, which moves "
                  f"far less with the machine's speed than CPU time): {nodes}; together {sw['total']:.1f}")
        if "floor" in out:
            fl = out["floor"]
            # one round: the two ping-pongs around its run (the table above has each round's drift)
            around = (f" (the mean of {fl['round_trips_per_s_before']:.0f} right before and "
                      f"{fl['round_trips_per_s_after']:.0f} right after the run over processes)" if repeat == 1 else "")
            print(f"floor (bare rclpy, same types, QoS and executor): {fl['round_trips_per_s']:.0f} round trips/s "
                  f"between two processes{around}"
                  f" -> {fl['processes_floor_steps_per_s']:.0f} steps/s for three hops "
                  f"(RTF {fl['processes_floor_real_time_factor']:.2f}x); {fl['message_cost_us']:.1f} us a message "
                  f"in one process -> {fl['composed_floor_steps_per_s']:.0f} steps/s for seven "
                  f"(RTF {fl['composed_floor_real_time_factor']:.2f}x)")
            if repeat == 1 and not 1 / DRIFT_WARN <= fl["drift"] <= DRIFT_WARN:
                print(f"note: the machine's speed moved during the run over processes (the ping-pong after it ran "
                      f"{fl['drift']:.2f}x the one before): its ratio to the floor is as much the machine's as the "
                      "graph's; --repeat 5 gives medians")
            print(f"graph / floor: processes {out['processes_of_floor']:.2f}, composed {out['composed_of_floor']:.2f}, "
                  f"composed over DDS {out['composed_dds_of_floor']:.2f}")
            print(f"graph-shaped floor (five processes, the graph's topics, fan-out and bytes, nothing computed): "
                  f"{out['shaped_floor_steps_per_s']:.0f} steps/s (RTF {out['shaped_floor_real_time_factor']:.2f}x); "
                  f"processes / shaped floor {out['processes_of_shaped_floor']:.2f}")
            us = out.get("processes_cpu_us_per_step", {}).get("total")
            if "shaped_floor_cpu_us_per_step" in out and us:
                own = us - out["shaped_floor_cpu_us_per_step"]
                print(f"CPU a step: {out['shaped_floor_cpu_us_per_step']:.0f} us to move the messages (the "
                      f"shaped floor), {us:.0f} us in the graph: the nodes' own work {own:.0f} us "
                      f"({own / us:.0%} of it)")
                mine = out.get("processes_own_work_us_per_step")
                if mine:
                    print("the nodes' own work a step (the graph's CPU a step less its stand-in's in the "
                          "shaped floor): " + ", ".join(f"{n} {v:.0f} us" for n, v in
                                                        sorted(mine.items(), key=lambda kv: -kv[1])))
        print("targets: " + "; ".join(
            f"{TARGETS[k][1]} >= {t['target']:g}: {'met' if t['met'] else 'missed'} ({t['value']:.2f}"
            + (f", met in {t['rounds_met']} of {repeat} rounds" if repeat > 1 else "") + ")"
            for k, t in out["targets"].items()))
    return 0


#: the speed targets of lockstep at 1 kHz with the recorder on: key -> (least value, what it is)
TARGETS = {"processes_real_time_factor": (1.5, "RTF over processes"),
           "composed_real_time_factor": (2.5, "RTF composed"),
           "processes_of_floor": (0.7, "processes / floor"),
           "composed_of_floor": (0.7, "composed / floor")}


def _targets(out: Dict[str, Any], rounds: List[Dict[str, Any]]) -> Dict[str, Dict[str, Any]]:
    """Each speed target this bench measured: its value (the median), whether that meets it,
    and in how many rounds it was met.
    """
    return {k: {"target": least, "value": out[k], "met": out[k] >= least,
                "rounds_met": sum(1 for r in rounds if r.get(k, -1.0) >= least)}
            for k, (least, _what) in TARGETS.items() if k in out}
