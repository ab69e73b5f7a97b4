"""``fo-quad sim`` (one run in-process) and ``fo-quad controllers``."""

from __future__ import annotations

import argparse
import time

from fo_quad_sim.cli.common import format_summary, scenario_from_args, strict_json


def cmd_sim(args: argparse.Namespace) -> int:
    """Run ``fo-quad sim``."""
    from fo_quad_sim.run.runner import simulate

    sc = scenario_from_args(args)
    t0 = time.perf_counter()
    log = simulate(sc)
    s = log.summary()
    s["window"] = list(sc.window)
    s["wall_time"] = round(time.perf_counter() - t0, 3)
    if args.json:
        print(strict_json(s))
    else:
        print(format_summary(s))
        print(f"wall time   {s['wall_time']:.2f} s")
    return 0


def cmd_controllers(args: argparse.Namespace) -> int:
    """``fo-quad controllers``: the registered laws."""
    from fo_quad_control.contract import REGISTRY, available

    for name in available():
        print(f"{name:12s} {REGISTRY[name].description}")
    return 0
