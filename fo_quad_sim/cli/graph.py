"""``fo-quad run`` and ``soak``: the node graph, started; ``bench-graph`` hands over to :mod:`fo_quad_sim.bench`."""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import threading
import time
from typing import Any, Dict, List

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.contract import NODES
from fo_quad_msgs.spawn import cpu_plan, describe_plan
from fo_quad_sim.cli.common import check_output, format_summary, scenario_from_args, strict_json
from fo_quad_sim.progress import Bar, wanted


def _default_bag(sc) -> str:

    return os.path.join("bags", time.strftime("%Y%m%d-%H%M%S") + f"-{sc.controller}")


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
    for key, names, code in (("refused", res.refused, 2), ("died_early", res.died_early, 1)):
        if names:
            # nothing ran: the nodes' own words, not an analysis of an empty bag
            if args.json:
                print(strict_json({"bag": bag, "codes": res.codes, "error": res.error, key: names}))
            what = (f"refused {'its' if len(names) == 1 else 'their'} parameters" if key == "refused"
                    else "exited before the run began")
            print(f"fo-quad run: the graph did not start, {' and '.join(names)} {what}: {res.error}",
                  file=sys.stderr)
            return code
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

def cmd_soak(args: argparse.Namespace) -> int:
    """Long lockstep run with the recorder: RSS of every process at start and end, dropped steps."""
    import tempfile

    from fo_quad_sim.bench.procstat import rss_kib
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
                    r = rss_kib(p.pid)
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



def cmd_bench_graph(args: argparse.Namespace) -> int:
    """Run ``fo-quad bench-graph`` (:func:`fo_quad_sim.bench.graph.bench_graph`)."""
    from fo_quad_sim.bench.graph import bench_graph

    return bench_graph(args)
