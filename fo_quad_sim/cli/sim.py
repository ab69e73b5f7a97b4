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
    """``fo-quad controllers``: the registered laws (ours and the installed plugins'), each with
    its description and, with ``--params``, its parameters; the plugins left out, with why.
    """
    from dataclasses import MISSING, fields

    from fo_quad_control.contract import BUILTIN, LEFT_OUT, REGISTRY, available
    from fo_quad_msgs.params import spec_of

    for name in available():
        spec = REGISTRY[name]
        origin = "" if name in BUILTIN else f"  (plugin: {spec.config_type.__module__})"
        print(f"{name:12s} {spec.description}{origin}")
        if not args.params:
            continue
        for f in fields(spec.config_type):
            if f.name.startswith("_"):
                continue
            default = f.default if f.default is not MISSING else f.default_factory()
            ps = spec_of(f)
            print(f"    {name}.{f.name} = {default!r}" + (f"  {ps.describe()}" if ps is not None else ""))
    for name, why in sorted(LEFT_OUT.items()):
        print(f"{name:12s} left out: {why}")
    return 0
