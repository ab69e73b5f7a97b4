"""``fo-quad margin`` and ``fo-quad variants``: delay margins and tables of RBF-ADFOBC variants."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from fo_quad_msgs.errors import ConfigError
from fo_quad_sim.cli.common import check_output, strict_json
from fo_quad_sim.progress import Bar, wanted


#: Delays a margin search runs together per round at most (each is one batched run).
MAX_PROBES = 256


def _gains_option(text: str, controller: str, beta: float, payload: float) -> dict:
    """``--gains``: a YAML mapping of law parameters, checked on the margin's first run."""
    from fo_quad_msgs.yamlio import load_yaml
    from fo_quad_sim.study.sweep import RunSpec

    gains = load_yaml(text, "--gains")
    if gains is None:
        gains = {}
    if not isinstance(gains, dict):
        raise ConfigError(f"--gains takes a mapping of the law's parameters (e.g. '{{tau_estimation: false}}'), "
                          f"got {text!r}")
    RunSpec("margin", controller, beta, payload, 0.0).scenario(gains=dict(gains))   # the law's own checks
    return gains


def cmd_margin(args: argparse.Namespace) -> int:
    """``fo-quad margin``."""
    from fo_quad_sim.study.margins import controller_margin

    if not 1 <= args.probes <= MAX_PROBES:
        raise ConfigError(f"--probes must be in 1..{MAX_PROBES}, got {args.probes}")
    if not (math.isfinite(args.factor) and args.factor > 1):
        raise ConfigError(f"--factor must be a finite number > 1 (the allowed RMSE growth), got {args.factor!r}")
    for name in ("beta", "payload"):
        if not math.isfinite(getattr(args, name)):
            raise ConfigError(f"--{name} must be finite, got {getattr(args, name)!r}")
    if not (math.isfinite(args.scan) and 1e-3 <= args.scan <= 0.5
            and abs(args.scan * 1e3 - round(args.scan * 1e3)) < 1e-6):
        raise ConfigError(f"--scan must be a whole number of milliseconds in [0.001, 0.5] s, got {args.scan!r}")
    if args.known_delay and args.controller != "rbf_adfobc":
        raise ConfigError("--known-delay applies to rbf_adfobc (our variant) only")
    if args.jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {args.jobs}")
    gains = _gains_option(args.gains, args.controller, args.beta, args.payload)
    n_scan = int(round(0.5 / args.scan)) + 1
    with Bar(n_scan, f"margin {args.controller}", unit="delays run", enabled=wanted(args)) as bar:
        seen = []

        def note(m):
            seen.append(m)
            if len(seen) >= n_scan:   # the scan is done; the bisection after it adds rounds
                bar.set_total(len(seen) + args.probes)
            bar.to(len(seen), m.strip())
        m, base, evals, failing = controller_margin(args.controller, beta=args.beta, payload=args.payload,
                                                    factor=args.factor, probes=args.probes, scan=args.scan,
                                                    log=note, known_delay=args.known_delay, jobs=args.jobs,
                                                    gains=gains)
        bar.finish()
    out = {"controller": args.controller, "known_delay": args.known_delay, "gains": gains, "beta": args.beta,
           "payload": args.payload, "factor": args.factor,
           "margin": m, "rmse_tau0": base, "evaluations": len(evals), "failing": [list(f) for f in failing]}
    if args.json:
        print(strict_json(out))
    else:
        print(f"delay margin of {args.controller}" + (f" with {gains}" if gains else "") + ": "
              + (f"{m:.3f} s" if m is not None else "none") +
              f" (RMSE at tau = 0: {base:.4f} m, limit {args.factor:g}x; {len(evals)} runs)")
        if failing:
            spans = ", ".join(f"{a:.3f}" if a == b else f"{a:.3f}-{b:.3f}" for a, b in failing)
            print(f"failing delays on the {1e3 * args.scan:g} ms scan: {spans} s"
                  + (" (not monotone: it recovers between them)" if len(failing) > 1 else ""))
    return 0


def cmd_variants(args: argparse.Namespace) -> int:
    """``fo-quad variants TABLE``: one table of RBF-ADFOBC variants (docs/rbf_adfobc_reproduction.md)."""
    from fo_quad_sim.study.variants import TABLES, markdown, run_table

    table = TABLES[args.table]
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError(f"--duration must be a finite number of seconds > 0, got {args.duration!r}")
    if args.jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {args.jobs}")
    if args.out:
        check_output(args.out, "--out", folder=False)
    runs = len(table.rows) * len(table.columns) * max(1, len(table.over))
    if not args.json:
        print(f"fo-quad variants {args.table}: {len(table.rows)} rows x {len(table.columns)} columns, {runs} runs",
              file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    with Bar(1, f"variants {args.table}", unit="steps simulated", enabled=wanted(args)) as bar:
        result = run_table(table, duration=args.duration, jobs=args.jobs, progress=bar.sweep_callback())
    result.update(table=args.table, runs=runs, wall_time=round(time.perf_counter() - t0, 3))
    text = markdown(result, table.cell)
    if args.out:
        Path(args.out).write_text(text + "\n")
    if args.json:
        print(strict_json(result))
    else:
        print(text)
        print(f"\n{runs} runs in {result['wall_time']:.1f} s" + (f"; written to {args.out}" if args.out else ""))
    return 0
