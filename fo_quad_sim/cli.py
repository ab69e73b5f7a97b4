"""``fo-quad``: the project's command line.

``fo-quad sim`` runs one scenario in-process (no ROS needed) and prints a summary,
or one JSON object with ``--json``.  Bad input exits with status 2 and a message
naming the field; an unstable run is a result (``stable: false``) and exits 0.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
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


def format_summary(s: Dict[str, Any]) -> str:
    """Human-readable form of a run summary."""
    lines = [
        f"controller {s['controller']}  beta {s['beta']:g}  payload {s['payload']:g} m/s^2  "
        f"tau {s['tau']:g} s  duration {s['duration']:g} s",
        f"stable      {'yes' if s['stable'] else 'NO: ' + str(s['cause'])}",
        f"RMSE        {_fmt(s['rmse'])} m  (3-D, window {s.get('window', [0, 30])})",
        "control RMS " + "  ".join(f"u{i + 1} {_fmt(v)}" for i, v in enumerate(s["u_rms"])),
        f"clipped     {s['clip_steps']} of {s['steps']} steps (Eq. 15 tilt/thrust limits)",
    ]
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


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``fo-quad``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "sim":
            return cmd_sim(args)
        if args.command == "controllers":
            from fo_quad_control.contract import REGISTRY, available
            for name in available():
                print(f"{name:12s} {REGISTRY[name].description}")
            return 0
    except ConfigError as exc:
        print(f"fo-quad: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fo-quad: interrupted", file=sys.stderr)
        return 130
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
