"""``fo-quad analyze``, ``export`` and ``replay``: recorded bags."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fo_quad_sim.cli.common import parse_window


def cmd_analyze(args: argparse.Namespace) -> int:
    """``fo-quad analyze``: table of metrics, optional CSV and figures."""
    import csv

    from fo_quad_sim.offline.analysis import analyze, format_table, read_run

    window = parse_window(args.window)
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
        from fo_quad_sim.offline.plots import plot_all, run_label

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


def cmd_export(args: argparse.Namespace) -> int:
    """``fo-quad export``: a bag to CSV files."""
    from fo_quad_sim.offline.analysis import export_csv

    for f in export_csv(args.bag, args.csv):
        print(f)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """``fo-quad replay``: republish a bag with its clock."""
    from fo_quad_sim.ros.replay import replay

    n = replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
               wait_subscribers=args.wait_subscribers, log=lambda m: print(m, file=sys.stderr))
    print(f"replayed {n} messages from {args.bag}", file=sys.stderr)
    return 0
