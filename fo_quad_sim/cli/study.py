"""``fo-quad paper`` and ``fo-quad margin``: the paper's grids, report and delay margins."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from fo_quad_msgs.errors import ConfigError


def cmd_paper(args: argparse.Namespace) -> int:
    """``fo-quad paper``: the grids, the margins and the report."""
    from fo_quad_sim.study.report import write_report
    from fo_quad_sim.study.sweep import ensemble_specs, ensemble_summary, grid_runs, progress_bar, run_specs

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
    mcs = () if args.no_margins else ("lqr", "fopid", "rbf_adfobc", "rbf_adfobc_stable")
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
              + (f", {len(extra)} round-off runs" if extra else "") + (f", {len(found)} delay margins" if found else "")
              + f" in {grid_wall:.1f} s)")
        for c in obj["claims"]:
            print(f"  - {c}")
    return 0


def cmd_margin(args: argparse.Namespace) -> int:
    """``fo-quad margin``."""
    from fo_quad_sim.study.sweep import controller_margin

    log = (lambda m: None) if args.json else (lambda m: print(m, file=sys.stderr, flush=True))
    if args.probes < 1:
        raise ConfigError(f"--probes must be >= 1, got {args.probes}")
    if args.known_delay and args.controller != "rbf_adfobc":
        raise ConfigError("--known-delay applies to rbf_adfobc (our variant) only")
    m, base, evals = controller_margin(args.controller, beta=args.beta, payload=args.payload,
                                       factor=args.factor, probes=args.probes, log=log, known_delay=args.known_delay)
    out = {"controller": args.controller, "known_delay": args.known_delay, "beta": args.beta,
           "payload": args.payload, "factor": args.factor,
           "margin": m, "rmse_tau0": base, "evaluations": len(evals)}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"delay margin of {args.controller}: " + (f"{m:.3f} s" if m is not None else "none") +
              f" (RMSE at tau = 0: {base:.4f} m, limit {args.factor:g}x; {len(evals)} runs)")
    return 0
