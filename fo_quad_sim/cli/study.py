"""``fo-quad paper``, ``montecarlo`` and ``tune``: the paper's grids and report, Monte Carlo studies, tuning."""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import time
from pathlib import Path

from fo_quad_msgs.errors import ConfigError
from fo_quad_sim.cli.common import check_output, strict_json
from fo_quad_sim.progress import Bar, wanted


#: What a report folder holds that ``fo-quad paper`` wrote (cleared before a new report).
REPORT_FILES = ("report.md", "results.json", "table*.csv", "roundoff.csv", "fig*.png", "fig*.svg")


def report_dir(out: str) -> Path:
    """Check ``--out`` before any run: a folder we can write (made if missing); the files an
    earlier report left there are removed, so the new one never sits beside stale tables.
    """
    check_output(out, "--out", folder=True)
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    for pattern in REPORT_FILES:
        for f in path.glob(pattern):
            f.unlink()
    return path


def _config_mapping(path: str, what: str) -> dict:
    """The mapping a ``--config`` YAML file of a study holds (``what``: montecarlo, tune)."""
    from fo_quad_msgs.yamlio import load_yaml

    if not Path(path).is_file():
        raise ConfigError(f"--config {path!r}: no such file")
    data = load_yaml(Path(path).read_text(encoding="utf-8"), f"{what} file {path!r}") or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{what} file {path!r} must hold a mapping")
    return data


def _check_executor(args: argparse.Namespace) -> None:
    """``--executor`` / ``--scheduler`` / ``--jobs`` of a sweep, checked before any run."""
    if args.executor == "dask":
        _check_scheduler(args.scheduler)
    elif args.scheduler:
        raise ConfigError("--scheduler applies to --executor dask")
    if args.jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {args.jobs}")


def _check_scheduler(address) -> None:
    """A dask scheduler we can reach, before any run (5 s to connect)."""
    if not address:
        raise ConfigError("--executor dask needs --scheduler ADDRESS (e.g. tcp://127.0.0.1:8786)")
    try:
        from distributed import Client
    except ImportError:
        raise ConfigError("--executor dask needs the dask.distributed package (pip install distributed)") from None
    import threading

    got: dict = {}

    def probe():
        try:
            with Client(address, timeout=5) as client:
                got["workers"] = len(client.scheduler_info().get("workers", {}))
        except BaseException as exc:   # handed to the caller below
            got["error"] = exc

    # (a server of another protocol can hold the handshake past the client's own timeout)
    th = threading.Thread(target=probe, name="fo_quad-dask-probe", daemon=True)
    th.start()
    th.join(10.0)
    try:
        if th.is_alive():
            raise RuntimeError("no dask handshake within 10 s")
        if "error" in got:
            raise got["error"]
        workers = got["workers"]
    except (OSError, TimeoutError, ValueError, TypeError) as exc:  # refused, unreachable, timed out, a bad address
        raise ConfigError(f"--scheduler {address!r}: no dask scheduler reached within 5 s "
                          f"({type(exc).__name__}: {str(exc)[:200]})") from None
    except Exception as exc:   # something answered, in another protocol (dask reads garbage as a size)
        why = str(exc)[:200] if isinstance(exc, RuntimeError) else "its reply is not in dask's protocol"
        raise ConfigError(f"--scheduler {address!r}: something answers there, but not as a dask scheduler "
                          f"({why})") from None
    if not workers:
        print(f"dask: the scheduler at {address} has no worker yet; the runs wait for one "
              f"(start one: dask worker {address})", file=sys.stderr, flush=True)


def cmd_paper(args: argparse.Namespace) -> int:
    """``fo-quad paper``: the grids, the margins and the report."""
    grids = [g.strip().upper() for g in args.grids.split(",") if g.strip()]
    bad = [g for g in grids if g not in "ABCD" or len(g) != 1]
    if bad or not grids:
        raise ConfigError(f"--grids must list some of A, B, C, D (comma-separated); got {args.grids!r}")
    _check_executor(args)
    from fo_quad_sim.study.outdir import OutputLock

    check_output(args.out, "--out", folder=True)
    with OutputLock(args.out):   # one study a folder: a second is refused, naming the first
        return _paper(args, grids)


def _paper(args: argparse.Namespace, grids) -> int:
    from fo_quad_sim.study.report import write_report
    from fo_quad_sim.study.sweep import ensemble_specs, ensemble_summary, grid_runs, run_specs

    report_dir(args.out)   # before the sweep: a bad --out must not cost the runs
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
    with Bar(1, "paper", unit="steps simulated", enabled=wanted(args)) as bar:
        out = run_specs(specs + extra, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
                        overrides=overrides, keep_logs=True, progress=bar.sweep_callback(),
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
        print(strict_json(obj, default=str))
    else:
        print(f"report: {Path(args.out) / 'report.md'} ({len(res)} runs"
              + (f", {len(extra)} round-off runs" if extra else "") + (f", {len(found)} delay margins" if found else "")
              + f" in {grid_wall:.1f} s)")
        for c in obj["claims"]:
            print(f"  - {c}")
    return 0


def cmd_montecarlo(args: argparse.Namespace) -> int:
    """``fo-quad montecarlo``: the study, its report and worst cases."""
    from fo_quad_sim.study.montecarlo import MonteCarloConfig, journal, run_montecarlo
    from fo_quad_sim.study.montecarlo_report import check_report_paths, write_report
    from fo_quad_sim.study.outdir import OutputLock

    data = _config_mapping(args.config, "montecarlo") if args.config else {}
    tuned = {}
    for item in args.tuned or ():
        label, sep, path = item.partition("=")
        if not sep or not label or not path:
            raise ConfigError(f"--tuned takes LABEL=FILE (e.g. lqr_tuned=lqr_tuned.yaml), got {item!r}")
        if label in tuned:
            raise ConfigError(f"--tuned {label}: that label is given twice")
        tuned[label] = {"file": str(Path(path).resolve())}
    cfg = MonteCarloConfig.from_mapping(data, base_dir=str(Path(args.config).parent) if args.config else None,
                                        more_variants=tuned,
                                        samples=args.samples, seed=args.seed, laws=args.laws,
                                        duration=args.duration)
    _check_executor(args)
    check_output(args.out, "--out", folder=True)
    check_report_paths(args.out)
    runs = cfg.samples * len(cfg.laws)
    with OutputLock(args.out):
        held = journal(cfg, args.out)
        if not args.json:
            print(f"fo-quad montecarlo: {cfg.samples} samples x {len(cfg.laws)} laws ({', '.join(cfg.laws)}) = "
                  f"{runs} runs of {cfg.duration:g} s, seed {cfg.seed}", file=sys.stderr, flush=True)
            if held.resumed:
                print(f"resuming: {held.resumed} of {runs} runs are kept in {held.csv}; flying the other "
                      f"{runs - held.resumed}", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        try:
            with Bar(1, "montecarlo", unit="steps simulated", enabled=wanted(args)) as bar:
                summary, rows, by_name = run_montecarlo(cfg, jobs=args.jobs, executor=args.executor,
                                                        scheduler=args.scheduler,
                                                        progress=bar.sweep_callback(), journal=held)
        except KeyboardInterrupt:
            print(f"\nfo-quad montecarlo: interrupted; {len(held.rows)} of {runs} runs are kept in {held.csv}: "
                  f"the same command resumes the study from there", file=sys.stderr, flush=True)
            return 130
        wall = time.perf_counter() - t0
        losses = None
        if args.explain_losses:
            from fo_quad_sim.study.losses import FIXES, explain_losses

            n_lost = sum(1 for r in rows if not r["stable"])
            if not args.json:
                print(f"explaining {n_lost} lost runs: each flown again with each of {len(FIXES)} changes",
                      file=sys.stderr, flush=True)
            try:
                with Bar(1, "lost runs", unit="steps simulated", enabled=wanted(args)) as bar:
                    losses = explain_losses(cfg, rows, jobs=args.jobs, executor=args.executor,
                                            scheduler=args.scheduler, progress=bar.sweep_callback())
            except KeyboardInterrupt:
                print("\nfo-quad montecarlo: interrupted while explaining the lost runs; the study's runs are kept "
                      f"in {held.csv} and the same command writes the report", file=sys.stderr, flush=True)
                return 130
        obj = write_report(cfg, summary, rows, by_name, args.out, wall_time=wall, losses=losses)
    if args.json:
        print(strict_json(obj))
        return 0
    print(f"report: {Path(args.out) / 'report.md'} ({runs} runs in {wall:.1f} s)")
    for law, s in obj["laws"].items():
        q = s["rmse"] or {}
        med = f"RMSE median {q['q50']:.4f} m, 95 % {q['q95']:.4f} m" if q else "no stable run"
        print(f"  {law:18s} stable {s['stable']}/{s['runs']} ({100 * (s['success_rate'] or 0):.1f} %), {med}")
    for law, picked in obj["worst"].items():
        if picked:
            print(f"  worst {law}: fo-quad sim --config {shlex.quote(picked[0]['file'])}")
    for law, v in (losses or {}).items():
        saved = ", ".join(f"{n} {c}" for n, c in v["saved_by"].items() if c)
        print(f"  {law}: {v['lost']} lost; saved by " + (saved or "none of the changes"))
    return 0


#: Scenario fields that ``fo-quad sim`` takes as flags, for the replay line of a gains file.
_SIM_FLAGS = {"payload": "--payload", "tau": "--tau", "initial_yaw": "--initial-yaw", "beta": "--beta",
              "duration": "--duration", "yaw_source": "--yaw-source", "dt": "--dt", "control_dt": "--control-dt"}


def _replay_lines(cfg, name: str) -> str:
    """How to fly a gains file: on both controller nodes (one node alone keeps the other loop at
    its defaults), and in-process on the tune's first scenario, with the fields it was tuned on.
    """
    f = shlex.quote(name)
    lines = [f"on the graph: ros2 run fo_quad position_controller --ros-args --params-file {f}, and the same "
             f"for attitude_controller (both loops take the gains)"]
    first = dict(cfg.scenarios[0]) if cfg.scenarios else {}
    if cfg.duration is not None:
        first["duration"] = cfg.duration
    flags = " ".join(f"{_SIM_FLAGS[k]} {shlex.quote(str(v))}" for k, v in first.items() if k in _SIM_FLAGS)
    other = sorted(k for k in first if k not in _SIM_FLAGS)
    lines.append(f"its first scenario in-process: fo-quad sim --config {f}" + (f" {flags}" if flags else "")
                 + (f" (and that scenario's {', '.join(other)}, which only a scenario file sets)" if other else ""))
    return "\n".join(lines)


def cmd_tune(args: argparse.Namespace) -> int:
    """``fo-quad tune``: tune a law's gains on scenarios; write a gains file (ROS parameter file)."""
    import functools

    from fo_quad_sim.study.sweep import run_scenarios
    from fo_quad_sim.study.outdir import OutputLock, fsync_write
    from fo_quad_sim.study.tune import TuneConfig, gains_file, tune

    data = _config_mapping(args.config, "tune")
    cfg = TuneConfig.from_mapping(data, generations=args.generations, population=args.population,
                                  optimizer=args.optimizer, seed=args.seed, duration=args.duration)
    _check_executor(args)
    out = args.out or f"{cfg.law}_tuned.yaml"
    check_output(out, "--out", folder=False)
    if args.checkpoint:
        check_output(args.checkpoint, "--checkpoint", folder=False)
        if os.path.abspath(args.checkpoint) == os.path.abspath(out) or (
                os.path.exists(out) and os.path.exists(args.checkpoint) and os.path.samefile(out, args.checkpoint)):
            raise ConfigError(f"--checkpoint {args.checkpoint} and --out {out} are the same file: the gains would "
                              "overwrite the checkpoint; give two paths")
    n = len(cfg.scenario_list())
    mc = cfg.sample_study()
    of = f", {mc.samples} of them Monte Carlo samples of seed {mc.seed}" if mc is not None else ""
    if not args.json:
        print(f"fo-quad tune: {cfg.law}, {len(cfg.params)} gains ({', '.join(p.name for p in cfg.params)}), "
              f"{cfg.optimizer.upper()} {cfg.generations} generations x {cfg.population} candidates on {n} "
              f"scenario(s){of}" + ("; cost: the worst scenario's" if cfg.aggregate == "max" else ""),
              file=sys.stderr, flush=True)
    run = functools.partial(run_scenarios, jobs=args.jobs, executor=args.executor, scheduler=args.scheduler)

    def resumed(g: int) -> None:
        if args.json:
            return
        if g >= cfg.generations:
            print(f"resuming {args.checkpoint}: it is at generation {g}, at or past the {cfg.generations} asked "
                  f"(--generations): no generation is flown, its best candidate is the result",
                  file=sys.stderr, flush=True)
        else:
            print(f"resuming {args.checkpoint} at generation {g}: flying generations {g + 1}..{cfg.generations} "
                  f"({'--generations' if args.generations is not None else 'the config file'} says "
                  f"{cfg.generations})", file=sys.stderr, flush=True)

    t0 = time.perf_counter()
    with OutputLock(out, folder=False):
        reached = [0]

        def progress(g, total, best):
            reached[0] = g
            bar.to(g, f"best cost {best:.4g}")

        try:
            with Bar(cfg.generations, f"tune {cfg.law}", unit="generations", enabled=wanted(args)) as bar:
                res = tune(cfg, checkpoint=args.checkpoint, run=run, resumed=resumed, progress=progress)
        except KeyboardInterrupt:
            kept = (f"{args.checkpoint} holds generation {reached[0]}: the same command resumes from there"
                    if args.checkpoint and reached[0] else
                    "nothing is kept (--checkpoint FILE keeps a tune's state after every generation)")
            print(f"\nfo-quad tune: interrupted; {kept}", file=sys.stderr, flush=True)
            return 130
        wall = time.perf_counter() - t0
        again = (f", resumed at generation {res['resumed_at']} from {Path(args.checkpoint).name}"
                 if res.get("resumed_at") else "")
        note = (f"fo-quad tune --config {shlex.quote(str(args.config))}: {cfg.optimizer} {res['generations']} x "
                f"{cfg.population}, "
                f"seed {cfg.seed}{again}; cost {res['cost']:.6g} ({cfg.aggregate} over {n} scenario(s){of}); "
                f"RMSE per scenario {[round(v, 6) for v in res['rmse']]}\n" + _replay_lines(cfg, Path(out).name))
        fsync_write(Path(out), gains_file(cfg.law, res["gains"], comment=note))
    res.update(file=str(out), wall_time=round(wall, 2))
    if args.json:
        print(strict_json(res))
        return 0
    print(f"gains: {out} (cost {res['cost']:.6g} in {wall:.1f} s)")
    for k, v in res["gains"].items():
        print(f"  {cfg.law}.{k} = {v}")
    return 0
