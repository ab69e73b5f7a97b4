"""What the ``fo-quad`` commands share: scenario flags, summaries, windows, signals."""

from __future__ import annotations

import argparse
import math
from typing import Any, Dict, Optional

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.jsonio import strict_json  # noqa: F401  (the commands print with it)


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


def _window_text(s: Dict[str, Any]) -> str:
    """The metrics window as it applies: cut at the run's end (a 3 s run has no 3-30 s)."""
    w0, w1 = (s.get("window") or [0.0, 30.0])[:2]
    dur = s.get("duration")
    if dur is not None and w1 > dur:
        return f"{w0:g}-{dur:g} s (of {w0:g}-{w1:g} s; the run ends at {dur:g} s)"
    return f"{w0:g}-{w1:g} s"


def _fmt(v: Optional[float]) -> str:
    return "unstable" if v is None else f"{v:.4f}"


def format_summary(s: Dict[str, Any], show_clips: bool = True) -> str:
    """Human-readable form of a run summary."""
    lines = [
        f"controller {s['controller']}{' (variant ' + str(s['variant']) + ')' if s.get('variant') else ''}  "
        f"beta {s['beta']:.10g}  payload {s['payload']:.10g} m/s^2  "
        f"tau {s['tau']:.10g} s  duration {s['duration']:.10g} s",
        f"stable      {'yes' if s['stable'] else 'NO: ' + str(s.get('cause') or s.get('analysis_error'))}",
        f"RMSE        {_fmt(s['rmse'])} m  (3-D, window {_window_text(s)})",
        "control RMS " + "  ".join(f"u{i + 1} {_fmt(v)}" for i, v in enumerate(s["u_rms"])),
    ]
    if show_clips:
        lines.append(f"clipped     {s['clip_steps']} of {s['steps']} steps (Eq. 15 tilt/thrust limits)")
    return "\n".join(lines)


def check_output(path: Optional[str], flag: str, *, folder: bool) -> None:
    """Refuse an output path that cannot be written, before any work is done.

    ``folder``: the path is a folder (made later if missing) rather than a file.  The folder
    that will hold it is made now and a probe file written and removed there (permission
    bits do not tell root, nor a read-only or pseudo file system).
    """
    import os
    import tempfile

    if not path:
        return
    if os.path.exists(path):
        if folder and not os.path.isdir(path):
            raise ConfigError(f"{flag} {path!r} exists and is not a folder")
        if not folder and os.path.isdir(path):
            raise ConfigError(f"{flag} {path!r} is a folder; give a file name")
    parent = path if (folder and os.path.isdir(path)) else os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(parent, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".fo_quad_probe"):
            pass
    except OSError as exc:
        raise ConfigError(f"{flag} {path!r}: cannot write in {parent!r} ({exc.strerror or exc})") from None


def parse_window(text: Optional[str]):
    """The ``--window T0:T1`` flag as a (t0, t1) pair in seconds, or None."""
    if text is None:
        return None
    try:
        a, b = (float(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(f"--window must be T0:T1 in seconds, got {text!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and 0 <= a < b):
        raise ConfigError(f"--window must satisfy 0 <= T0 < T1, both finite, got {text!r}")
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
