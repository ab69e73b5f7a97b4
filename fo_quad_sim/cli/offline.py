"""``fo-quad analyze``, ``export`` and ``replay``: recorded bags; ``swap``: a running graph."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from fo_quad_sim.cli.common import check_output, parse_window, strict_json


def cmd_analyze(args: argparse.Namespace) -> int:
    """``fo-quad analyze``: table of metrics, optional CSV and figures."""
    import csv

    from fo_quad_sim.offline.analysis import (analyze, format_outcome, format_realtime, format_segments, format_table,
                                              read_run)

    window = parse_window(args.window)
    check_output(args.csv, "--csv", folder=False)
    check_output(args.plot, "--plot", folder=True)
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
        print(strict_json(rows[0] if len(rows) == 1 else rows))
    else:
        print(format_table(rows))
        for fmt in (format_outcome, format_realtime):
            for r in rows:
                if line := fmt(r):
                    print(f"{Path(str(r['bag'])).name}: {line}")
        segs = format_segments(rows)
        if segs:
            print("\nrun-time swaps (segments):\n" + segs)
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """``fo-quad export``: a bag to CSV files."""
    from fo_quad_sim.offline.analysis import export_csv

    check_output(args.csv, "--csv", folder=True)
    files, warning = export_csv(args.bag, args.csv, with_warning=True)
    if warning:
        print(f"fo-quad: warning: {warning}; the CSV holds the steps that could be read", file=sys.stderr)
    for f in files:
        print(f)
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    """``fo-quad replay``: republish a bag with its clock."""
    from fo_quad_sim.ros.replay import replay

    n = replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
               wait_subscribers=args.wait_subscribers, log=lambda m: print(m, file=sys.stderr))
    print(f"replayed {n} messages from {args.bag}", file=sys.stderr)
    return 0


def check_namespace(ns: str) -> str:
    """A ROS namespace (``""``: the root), or :class:`ConfigError` saying what is wrong with it."""
    from fo_quad_msgs.errors import ConfigError

    if not ns:
        return ns
    full = ns if ns.startswith("/") else "/" + ns
    import re

    if full != "/" and (not re.fullmatch(r"(/[A-Za-z_][A-Za-z0-9_]*)+", full)):
        raise ConfigError(f"--namespace {ns!r} is not a ROS namespace: tokens of letters, digits and _ "
                          "(not starting with a digit), separated by /")
    return ns


def cmd_swap(args: argparse.Namespace) -> int:
    """``fo-quad swap``: both loops of a running graph to another law at one step."""
    from fo_quad_control.contract import available
    from fo_quad_msgs.errors import ConfigError
    from fo_quad_msgs.yamlio import load_yaml
    from fo_quad_sim.launch.bringup import gain_as_declared

    if args.law not in available():
        raise ConfigError(f"LAW must be one of {available()}, got {args.law!r}")
    gains = {}
    for item in args.sets:
        key, sep, text = item.partition("=")
        if not sep or "." not in key or key.split(".", 1)[0] not in available():
            raise ConfigError(f"--set takes LAW.FIELD=VALUE with LAW one of {available()}, got {item!r}")
        gains[key] = gain_as_declared(*key.split(".", 1), load_yaml(text, f"--set {item!r}"))
    if not (isinstance(args.timeout, float) and math.isfinite(args.timeout) and 0 < args.timeout <= 3600):
        raise ConfigError(f"--timeout must be in (0, 3600] s, got {args.timeout!r}")
    if args.at is not None and not (math.isfinite(args.at) and args.at >= 0):
        raise ConfigError(f"--at must be a simulated time >= 0 s, got {args.at!r}")
    check_namespace(args.namespace)
    from fo_quad_sim.launch.bringup import graph_of_this_shell

    mine = graph_of_this_shell()
    if mine is not None and str(mine["domain"]) != os.environ.get("ROS_DOMAIN_ID"):
        os.environ["ROS_DOMAIN_ID"] = str(mine["domain"])
        print(f"the graph of fo-quad run (pid {mine['pid']}) in this shell: ROS_DOMAIN_ID {mine['domain']}",
              file=sys.stderr)
    from fo_quad_sim.ros.swap import swap_both

    res = swap_both(args.law, gains, at=args.at, lead=args.lead, namespace=args.namespace,
                    timeout=args.timeout, log=lambda m: print(m, file=sys.stderr))
    if args.json:
        print(strict_json(res))
    else:
        for n, t in res["applied"].items():
            already = f"already {args.law}" + (" with these gains" if gains else "")
            print(f"{n}: {already if t is None else f'{args.law} from t = {t:.3f} s'}")
    return 0
