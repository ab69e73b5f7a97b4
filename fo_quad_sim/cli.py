"""``fo-quad``: the project's command line.

``fo-quad sim`` runs one scenario in-process (no ROS needed) and prints a summary,
or one JSON object with ``--json``.  Bad input exits with status 2 and a message
naming the field; an unstable run is a result (``stable: false``) and exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

from fo_quad_control.config_util import ConfigError

__all__ = ["main", "build_parser"]


def _scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", help="scenario YAML file (default: built-in defaults)")
    p.add_argument("--controller", help="lqr | fopid | rbf_adfobc (both loops)")
    p.add_argument("--beta", type=float, help="fractional order of RBF-ADFOBC, in (-1, 1)")
    p.add_argument("--payload", type=float, help="payload: the constant disturbance d3 [m/s^2]")
    p.add_argument("--tau", type=float, help="thrust-path transport delay [s], a multiple of dt")
    p.add_argument("--duration", type=float, help="simulated time [s]")
    p.add_argument("--initial-yaw", type=float, dest="initial_yaw", help="initial yaw [rad] (default 0)")
    p.add_argument("--yaw-source", choices=("desired", "measured"), dest="yaw_source",
                   help="yaw used by the Eq. 15 inversion")
    p.add_argument("--dt", type=float, help="plant RK4 step [s]")
    p.add_argument("--control-dt", type=float, dest="control_dt", help="control period [s]")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fo-quad``."""
    parser = argparse.ArgumentParser(prog="fo-quad", description=(
        "fo_quad: RBF-ADFOBC quadrotor software-in-the-loop stack (Yang & Zhang 2023)"))
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("sim", help="run one scenario in-process and print its metrics")
    _scenario_args(sim)
    run = sub.add_parser("run", help="run the node graph (separate processes), record a bag, analyse it")
    _scenario_args(run)
    run.add_argument("--bag", metavar="DIR", help="bag directory to write (default bags/<time>-<controller>)")
    run.add_argument("--compose", action="store_true", help="all nodes in one process, one executor")
    run.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="plant timing")
    run.add_argument("--timeout", type=float, default=5.0, help="lockstep: seconds to wait for a command")
    run.add_argument("--logs", metavar="DIR", help="keep each node's log in DIR")
    an = sub.add_parser("analyze", help="metrics (and plots) of recorded bags, read with rosbags alone")
    an.add_argument("bags", nargs="+", metavar="BAG")
    an.add_argument("--window", default=None, help="metrics window T0:T1 in s (default the bag's, 0:30)")
    an.add_argument("--json", action="store_true", help="JSON: an object for one bag, a list for several")
    an.add_argument("--csv", metavar="FILE", help="also write the comparison table as CSV")
    an.add_argument("--plot", metavar="DIR", help="write figures (3-D track, error, controls, internals)")
    an.add_argument("--svg", action="store_true", help="figures as SVG instead of PNG")
    ex = sub.add_parser("export", help="export a bag to CSV (run.csv, diagnostics_*.csv)")
    ex.add_argument("bag", metavar="BAG")
    ex.add_argument("--csv", metavar="DIR", required=True, help="output directory")
    rp = sub.add_parser("replay", help="republish a bag with its /clock, as ros2 bag play does")
    rp.add_argument("bag", metavar="BAG")
    rp.add_argument("--rate", type=float, default=1.0, help="playback speed factor (> 0)")
    rp.add_argument("--topics", nargs="+", help="only these topics (recorded names, e.g. /odom)")
    rp.add_argument("--loop", action="store_true", help="start over at the end")
    rp.add_argument("--wait-for-subscribers", type=int, default=0, dest="wait_subscribers",
                    help="wait until every topic has this many subscribers before starting")
    b = sub.add_parser("bench", help="per-step cost of each controller and in-process speed (benchmark)")
    b.add_argument("--steps", type=int, default=2000, help="control steps timed per controller")
    b.add_argument("--graph", action="store_true", help=argparse.SUPPRESS)  # default now; kept for old scripts
    b.add_argument("--no-graph", action="store_true", help="skip (d), the node graph's real-time factor")
    b.add_argument("--no-paper", action="store_true", help="skip (c), the wall time of the paper's grids A-D")
    b.add_argument("--batch-seconds", type=float, default=3.0, help="simulated seconds of the (b) runs")
    b.add_argument("--json", action="store_true")
    bench = sub.add_parser("bench-graph", help="measure the node graph's lockstep real-time factor")
    bench.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    bench.add_argument("--controller", default="lqr")
    bench.add_argument("--json", action="store_true")
    pp = sub.add_parser("paper", help="run the paper's grids A-D and write the report (tables, figures, claims)")
    pp.add_argument("--grids", default="A,B,C,D", help="comma-separated subset of A,B,C,D")
    pp.add_argument("--jobs", type=int, default=2, help="parallel worker processes (local executor)")
    pp.add_argument("--out", default="report", help="report folder")
    pp.add_argument("--executor", choices=("local", "dask"), default="local")
    pp.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler address")
    pp.add_argument("--no-margins", action="store_true", help="skip the delay margins")
    pp.add_argument("--duration", type=float, default=None, help="override the 30 s run length (quick looks)")
    pp.add_argument("--ensemble", type=int, default=8, metavar="N",
                    help="round-off sensitivity: grid D N times, starts 1e-9 m apart (0: skip; default 8)")
    pp.add_argument("--json", action="store_true", help="print results.json to stdout")
    mg = sub.add_parser("margin", help="delay margin on the thrust-path delay, to 1 ms (batched multisection)")
    mg.add_argument("--controller", required=True)
    mg.add_argument("--beta", type=float, default=0.5)
    mg.add_argument("--payload", type=float, default=2.0)
    mg.add_argument("--factor", type=float, default=2.0, help="allowed RMSE growth over tau = 0")
    mg.add_argument("--probes", type=int, default=22,
                    help="delays run together per round (1: plain bisection, one run at a time)")
    mg.add_argument("--json", action="store_true")
    so = sub.add_parser("soak", help="long lockstep run: memory of every process and dropped steps (benchmark)")
    so.add_argument("--duration", type=float, default=600.0, help="simulated seconds (default 10 min)")
    so.add_argument("--controller", default="lqr")
    so.add_argument("--json", action="store_true")
    sub.add_parser("controllers", help="list the registered controllers")
    return parser


def scenario_from_args(args: argparse.Namespace):
    """Scenario from ``--config`` (or defaults) with the explicit flags applied."""
    from .scenario import Scenario, load_scenario, scenario_from_mapping

    keys = ("controller", "beta", "payload", "tau", "duration", "initial_yaw", "yaw_source",
            "dt", "control_dt")
    overrides = {k: getattr(args, k) for k in keys if getattr(args, k, None) is not None}
    if args.config:
        return load_scenario(args.config, **overrides)
    return scenario_from_mapping(overrides, Scenario())


def _fmt(v: Optional[float]) -> str:
    return "unstable" if v is None else f"{v:.4f}"


def format_summary(s: Dict[str, Any], show_clips: bool = True) -> str:
    """Human-readable form of a run summary."""
    lines = [
        f"controller {s['controller']}  beta {s['beta']:g}  payload {s['payload']:g} m/s^2  "
        f"tau {s['tau']:g} s  duration {s['duration']:g} s",
        f"stable      {'yes' if s['stable'] else 'NO: ' + str(s['cause'])}",
        f"RMSE        {_fmt(s['rmse'])} m  (3-D, window {s.get('window', [0, 30])})",
        "control RMS " + "  ".join(f"u{i + 1} {_fmt(v)}" for i, v in enumerate(s["u_rms"])),
    ]
    if show_clips:
        lines.append(f"clipped     {s['clip_steps']} of {s['steps']} steps (Eq. 15 tilt/thrust limits)")
    return "\n".join(lines)


def cmd_sim(args: argparse.Namespace) -> int:
    """Run ``fo-quad sim``."""
    from .runner import simulate

    sc = scenario_from_args(args)
    t0 = time.perf_counter()
    log = simulate(sc)
    s = log.summary()
    s["window"] = list(sc.window)
    s["wall_time"] = round(time.perf_counter() - t0, 3)
    if args.json:
        print(json.dumps(s))
    else:
        print(format_summary(s))
        print(f"wall time   {s['wall_time']:.2f} s")
    return 0


def _default_bag(sc) -> str:
    import os

    return os.path.join("bags", time.strftime("%Y%m%d-%H%M%S") + f"-{sc.controller}")


def cmd_run(args: argparse.Namespace) -> int:
    """Run ``fo-quad run``: graph, bag, analysis.  Exit 0 done, 1 graph error, 3 unstable."""
    import os

    from .analysis import BagError, analyze
    from .bringup import run_graph

    sc = scenario_from_args(args)
    bag = args.bag or _default_bag(sc)
    if os.path.exists(bag):
        raise ConfigError(f"--bag {bag!r} already exists; choose a new directory")
    if not args.json:
        print(f"fo-quad run: {sc.controller}, payload {sc.payload:g}, tau {sc.tau:g} s, "
              f"{sc.duration:g} s simulated -> {bag}", file=sys.stderr, flush=True)
    res = run_graph(sc, bag=bag, compose=args.compose, mode=args.mode, timeout=args.timeout,
                    log_dir=args.logs, progress=not args.json)
    summary: Dict[str, Any] = {"bag": bag, "wall_time": round(res.wall_time, 3),
                               "codes": res.codes, "error": res.error or None}
    try:
        summary.update(analyze(bag))
    except BagError as exc:
        summary.update({"stable": False, "rmse": None, "u_rms": [None] * 4, "analysis_error": str(exc)})
    summary["real_time_factor"] = round(sc.duration / res.wall_time, 3) if res.wall_time and summary.get(
        "stable") else None
    if args.json:
        print(json.dumps(summary))
    else:
        s = dict(summary)
        for k in ("controller", "beta", "payload", "tau", "duration"):
            if s.get(k) is None:
                s[k] = getattr(sc, k)
        print(format_summary(s, show_clips=False))
        print(f"bag         {bag}")
        print(f"wall time   {res.wall_time:.2f} s (real-time factor {summary['real_time_factor']})")
        if res.error:
            print(f"graph       {res.error}")
    if res.error and res.error != "interrupted":
        return 3 if "unstable" in res.error else 1
    if res.error == "interrupted":
        return 130
    return 0 if summary.get("stable") else 3


def _window(text: Optional[str]):
    if text is None:
        return None
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(f"--window must be T0:T1 in seconds, got {text!r}") from None
    if not (0 <= a < b):
        raise ConfigError(f"--window must satisfy 0 <= T0 < T1, got {text!r}")
    return (a, b)


def cmd_analyze(args: argparse.Namespace) -> int:
    """``fo-quad analyze``: table of metrics, optional CSV and figures."""
    import csv

    from .analysis import analyze, format_table, read_run

    window = _window(args.window)
    rows = [analyze(b, window) for b in args.bags]
    for r in rows:
        if r.get("warning"):
            print(f"fo-quad: warning: {r['warning']}", file=sys.stderr)
    if args.csv:
        keys = ["bag", "controller", "beta", "payload", "tau", "stable", "rmse", "u1", "u2", "u3", "u4"]
        with open(args.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(keys)
            for r in rows:
                u = r.get("u_rms") or [None] * 4
                w.writerow([r["bag"], r.get("controller"), r.get("beta"), r.get("payload"), r.get("tau"),
                            r.get("stable"), r.get("rmse"), *u])
    if args.plot:
        from .plots import plot_all, run_label

        runs = [read_run(b) for b in args.bags]
        labels = [run_label(r) for r in runs]
        if len(set(labels)) < len(labels):
            labels = [f"{lab} ({Path(b).name})" for lab, b in zip(labels, args.bags)]
        files = plot_all(list(zip(labels, runs)), args.plot, "svg" if args.svg else "png")
        if not args.json:
            print("figures: " + ", ".join(str(f) for f in files), file=sys.stderr)
    if args.json:
        print(json.dumps(rows[0] if len(rows) == 1 else rows))
    else:
        print(format_table(rows))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Where the time goes, measured now on this machine.

    (a) controller step cost, (b) in-process steps per second single-run and batched,
    (c) wall time of the paper's grids, (d) the node graph's real-time factor.
    """
    from fo_quad_control.contract import available

    from .batch import simulate_batch
    from .observation import observe_state
    from .runner import build_controllers, simulate
    from .scenario import Scenario
    from .sweep import grid_runs, run_specs
    from .trajectories import Helix

    out: Dict[str, Any] = {"controllers": {}, "machine": {"cpus": os.cpu_count()}}
    traj = Helix()
    secs = float(args.batch_seconds)
    n_steps = int(round(secs / 1e-3))
    grid = grid_runs("ABCD")
    unique = {(g.controller, g.beta, g.payload, g.tau): g for g in grid}
    for name in available():
        sc = Scenario(controller=name, duration=1.0)
        pos, att = build_controllers(sc)
        pos.reset()
        att.reset()
        log = simulate(Scenario(controller=name, duration=args.steps * sc.control_dt, tau=0.0))
        states = [observe_state(x) for x in log.x]
        t0 = time.perf_counter()
        for k, x in enumerate(states):
            t = k * sc.control_dt
            cmd = pos.step(t, x, traj(t))
            att.step(t, x, cmd.setpoint)
        per = (time.perf_counter() - t0) / len(states) * 1e6
        runs = [g.scenario(duration=secs, window=(0.0, secs)) for g in unique.values() if g.controller == name]
        simulate_batch([r.with_(duration=0.05, window=(0.0, 0.05)) for r in runs[:2]])   # warm caches, compile
        t0 = time.perf_counter()
        simulate(runs[0])
        single = n_steps / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        simulate_batch(runs)
        batched = len(runs) * n_steps / (time.perf_counter() - t0)
        out["controllers"][name] = {"step_us": round(per, 1), "single_steps_per_s": round(single),
                                    "single_real_time_factor": round(single * 1e-3, 2),
                                    "batch_runs": len(runs), "batched_run_steps_per_s": round(batched),
                                    "batched_speedup": round(batched / single, 2)}
    if not args.no_paper:
        from .sweep import ensemble_specs

        t0 = time.perf_counter()
        run_specs(grid, jobs=2)
        wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_specs(grid + ensemble_specs(8), jobs=2, margin_controllers=("lqr", "fopid", "rbf_adfobc"))
        full = time.perf_counter() - t0
        per_run = sum(30.0 * 1e3 / out["controllers"][c]["single_steps_per_s"] for c, *_ in unique)
        out["paper"] = {"runs": len(unique), "grid_wall_s": round(wall, 1), "jobs": 2,
                        "with_margins_and_ensemble_wall_s": round(full, 1),
                        "per_run_estimate_s": round(per_run, 1), "speedup_vs_per_run": round(per_run / wall, 2)}
    if not args.no_graph:
        import io
        from contextlib import redirect_stdout
        buf = io.StringIO()
        with redirect_stdout(buf):
            cmd_bench_graph(argparse.Namespace(duration=10.0, controller="lqr", json=True))
        out["graph"] = json.loads(buf.getvalue())
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"(a) per control step (both loops), scalar path:  [{out['machine']['cpus']} CPUs]")
    for name, r in out["controllers"].items():
        print(f"      {name:11s} {r['step_us']:8.1f} us")
    print(f"(b) in-process closed loop, 1 ms steps, {secs:g} s runs:")
    for name, r in out["controllers"].items():
        print(f"      {name:11s} single {r['single_steps_per_s']:7d} steps/s (RTF {r['single_real_time_factor']:.2f}x)"
              f"   batched x{r['batch_runs']:<3d} {r['batched_run_steps_per_s']:8d} run-steps/s"
              f"   speed-up {r['batched_speedup']:.2f}x")
    if "paper" in out:
        pp = out["paper"]
        print(f"(c) fo-quad paper grids A-D ({pp['runs']} runs x 30 s, {pp['jobs']} jobs): "
              f"{pp['grid_wall_s']:.1f} s wall;"
              f" one run at a time would take ~{pp['per_run_estimate_s']:.0f} s ({pp['speedup_vs_per_run']:.1f}x);\n"
              f"    with the 3 delay margins and the 84-run round-off ensemble (the `paper` default): "
              f"{pp['with_margins_and_ensemble_wall_s']:.1f} s")
    if "graph" in out:
        g = out["graph"]
        print(f"(d) node graph (lqr, 10 s, lockstep): processes {g['processes_real_time_factor']:.2f}x, composed "
              f"{g['composed_real_time_factor']:.2f}x real time")
    return 0


def cmd_paper(args: argparse.Namespace) -> int:
    """``fo-quad paper``: the grids, the margins and the report."""
    from .report import write_report
    from .sweep import ensemble_specs, ensemble_summary, grid_runs, progress_bar, run_specs

    grids = [g.strip().upper() for g in args.grids.split(",") if g.strip()]
    bad = [g for g in grids if g not in "ABCD" or len(g) != 1]
    if bad:
        raise ConfigError(f"--grids must list A, B, C, D; got {bad}")
    if args.jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {args.jobs}")
    specs = grid_runs(grids)
    overrides = {} if args.duration is None else {"duration": args.duration,
                                                  "window": (0.0, min(30.0, args.duration))}
    n_ens = args.ensemble if ("D" in grids and args.duration is None) else 0
    if n_ens == 1 or n_ens < 0:
        raise ConfigError(f"--ensemble must be 0 or >= 2, got {args.ensemble}")
    extra = ensemble_specs(n_ens) if n_ens else []
    t0 = time.perf_counter()
    mcs = () if args.no_margins else ("lqr", "fopid", "rbf_adfobc")
    if mcs and not args.json:
        print("grids" + (", round-off ensemble" if extra else "") + " and delay margins, on the same workers ...",
              file=sys.stderr, flush=True)
    out = run_specs(specs + extra, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
                    overrides=overrides, keep_logs=True, progress=None if args.json else progress_bar,
                    margin_controllers=mcs)
    res, traces = out[0], out[1]
    found = out[2] if mcs else {}
    ensemble = ensemble_summary(res, n_ens) if n_ens else None
    res = {k: v for k, v in res.items() if "@" not in k}
    traces = {k: v for k, v in traces.items() if "@" not in k}
    grid_wall = time.perf_counter() - t0
    obj = write_report(res, traces, found, args.out, wall_time=time.perf_counter() - t0,
                       duration=30.0 if args.duration is None else args.duration, ensemble=ensemble,
                       extra={"sweep_wall_time": round(grid_wall, 2)})
    if args.json:
        print(json.dumps(obj, default=str))
    else:
        print(f"report: {Path(args.out) / 'report.md'} ({len(res)} runs"
              + (f", {len(extra)} round-off runs" if extra else "") + (", 3 delay margins" if found else "")
              + f" in {grid_wall:.1f} s)")
        for c in obj["claims"]:
            print(f"  - {c}")
    return 0


def cmd_margin(args: argparse.Namespace) -> int:
    """``fo-quad margin``."""
    from .sweep import controller_margin

    log = (lambda m: None) if args.json else (lambda m: print(m, file=sys.stderr, flush=True))
    if args.probes < 1:
        raise ConfigError(f"--probes must be >= 1, got {args.probes}")
    m, base, evals = controller_margin(args.controller, beta=args.beta, payload=args.payload,
                                       factor=args.factor, probes=args.probes, log=log)
    out = {"controller": args.controller, "beta": args.beta, "payload": args.payload, "factor": args.factor,
           "margin": m, "rmse_tau0": base, "evaluations": len(evals)}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"delay margin of {args.controller}: " + (f"{m:.3f} s" if m is not None else "none") +
              f" (RMSE at tau = 0: {base:.4f} m, limit {args.factor:g}x; {len(evals)} runs)")
    return 0


def _rss_kib(pid: int) -> Optional[int]:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        return None
    return None


def cmd_soak(args: argparse.Namespace) -> int:
    """Long lockstep run with the recorder: RSS of every process at start and end, dropped steps."""
    import tempfile
    import threading

    from .analysis import read_run
    from .bringup import run_graph
    from .scenario import Scenario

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

    res = run_graph(sc, bag=f"{tmp}/bag", log_dir=f"{tmp}/logs", on_start=on_start, progress=not args.json)
    stop.set()
    run = read_run(f"{tmp}/bag")
    steps = int(round(sc.duration / sc.control_dt))
    out = {"duration": sc.duration, "steps_expected": steps, "steps_in_bag": int(len(run.t)),
           "dropped": {t: steps - c for t, c in run.counts.items() if t.startswith(("/odom", "/cmd", "/clock",
                                                                                   "/reference", "/diagnostics"))},
           "rss_kib": {n: {"start": v[0], "end": v[-1], "max": max(v)} for n, v in samples.items() if v},
           "wall_s": round(res.wall_time, 1), "error": res.error or None, "bag": f"{tmp}/bag"}
    if args.json:
        print(json.dumps(out))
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
    """Lockstep real-time factor of the graph, separate processes and composed, recorder on."""
    import shutil
    import tempfile

    from .bringup import run_graph
    from .scenario import Scenario

    # The helix climbs 0.2 m/s: past 500 s it leaves the default 100 m bound by design, so the bound
    # follows the reference (a soak is about the plumbing, not about a 100 m box).
    sc = Scenario(controller=args.controller, duration=args.duration,
                  divergence_bound=max(100.0, 0.2 * args.duration + 100.0))
    out: Dict[str, Any] = {"duration": args.duration, "control_rate_hz": round(1.0 / sc.control_dt)}
    for label, compose in (("processes", False), ("composed", True)):
        tmp = tempfile.mkdtemp(prefix="fo_quad_bench_")
        try:
            res = run_graph(sc, bag=f"{tmp}/bag", compose=compose)
            if res.error:
                raise RuntimeError(f"{label}: {res.error}")
            from .analysis import read_run

            stepping = float(read_run(f"{tmp}/bag").plant_status.get("wall_s") or res.wall_time)
            out[f"{label}_wall_s"] = round(stepping, 3)
            out[f"{label}_total_wall_s"] = round(res.wall_time, 3)
            out[f"{label}_real_time_factor"] = round(args.duration / stepping, 3)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    out["composed_over_processes"] = round(out["composed_real_time_factor"] / out["processes_real_time_factor"], 3)
    if args.json:
        print(json.dumps(out))
    else:
        print(f"lockstep at {out['control_rate_hz']} Hz, {args.duration:g} s simulated, recorder on "
              "(wall time from the plant's first to last step; start-up excluded)")
        print(f"separate processes: {out['processes_wall_s']:.2f} s wall, real-time factor "
              f"{out['processes_real_time_factor']:.2f}x")
        print(f"composed:           {out['composed_wall_s']:.2f} s wall, real-time factor "
              f"{out['composed_real_time_factor']:.2f}x")
        print(f"composed / processes: {out['composed_over_processes']:.2f}")
    return 0


def _sigterm_as_interrupt() -> None:
    """SIGTERM takes the same clean path as Ctrl-C (children stopped, bag finalized)."""
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not in the main thread (e.g. called from a test thread)
        pass


def _cmd_export(args: argparse.Namespace) -> int:
    from .analysis import export_csv

    for f in export_csv(args.bag, args.csv):
        print(f)
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from .replay import replay

    n = replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
               wait_subscribers=args.wait_subscribers, log=lambda m: print(m, file=sys.stderr))
    print(f"replayed {n} messages from {args.bag}", file=sys.stderr)
    return 0


def _cmd_controllers(args: argparse.Namespace) -> int:
    from fo_quad_control.contract import REGISTRY, available

    for name in available():
        print(f"{name:12s} {REGISTRY[name].description}")
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``fo-quad``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command in ("run", "soak", "replay", "paper", "bench-graph"):
        _sigterm_as_interrupt()
    commands = {"sim": cmd_sim, "run": cmd_run, "bench-graph": cmd_bench_graph, "bench": cmd_bench,
                "soak": cmd_soak, "paper": cmd_paper, "margin": cmd_margin, "analyze": cmd_analyze,
                "export": _cmd_export, "replay": _cmd_replay, "controllers": _cmd_controllers}
    try:
        if args.command in commands:
            return commands[args.command](args)
    except ConfigError as exc:
        print(f"fo-quad: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # BagError and other input errors
        from .analysis import BagError
        if not isinstance(exc, BagError):
            raise
        print(f"fo-quad: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fo-quad: interrupted", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
