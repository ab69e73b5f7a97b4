"""What the ``fo-quad`` commands share: scenario flags, summaries, windows, signals."""

from __future__ import annotations

import argparse
from typing import Any, Dict, Optional

from fo_quad_msgs.errors import ConfigError


def scenario_from_args(args: argparse.Namespace):
    """Scenario from ``--config`` (or defaults) with the explicit flags applied."""
    from fo_quad_sim.model.scenario import Scenario, load_scenario, scenario_from_mapping

    keys = ("controller", "beta", "payload", "tau", "duration", "initial_yaw", "yaw_source",
            "dt", "control_dt")
    overrides = {k: getattr(args, k) for k in keys if getattr(args, k, None) is not None}
    sc = load_scenario(args.config, **overrides) if args.config else scenario_from_mapping(overrides, Scenario())
    variant = getattr(args, "variant", None)
    if variant is not None:
        if sc.controller != "rbf_adfobc":
            raise ConfigError(f"--variant applies to rbf_adfobc, not to {sc.controller!r}")
        sc = sc.with_(gains=dict(sc.gains, variant=variant))
    return sc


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


def parse_window(text: Optional[str]):
    """The ``--window T0:T1`` flag as a (t0, t1) pair in seconds, or None."""
    if text is None:
        return None
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(f"--window must be T0:T1 in seconds, got {text!r}") from None
    if not (0 <= a < b):
        raise ConfigError(f"--window must satisfy 0 <= T0 < T1, got {text!r}")
    return (a, b)


def sigterm_as_interrupt() -> None:
    """SIGINT and SIGTERM take the clean path of Ctrl-C (children stopped, bag finalized).

    SIGINT is restored too: a process started in the background of a non-interactive
    shell inherits SIGINT ignored, and would then let Ctrl-C (or a supervisor's SIGINT)
    pass unnoticed.
    """
    import signal

    def handler(signum, frame):
        raise KeyboardInterrupt

    try:
        signal.signal(signal.SIGTERM, handler)
        signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:  # not in the main thread (e.g. called from a test thread)
        pass
