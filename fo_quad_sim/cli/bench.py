"""``fo-quad bench``: per-step cost and in-process speed (a benchmark, prints measured ratios)."""

from __future__ import annotations

import argparse
import math
import json
import os
import time
from typing import Any, Dict

from fo_quad_msgs.errors import ConfigError
from fo_quad_sim.cli.common import strict_json
from fo_quad_sim.bench.bags import bench_bag_reading, bench_bag_writing
from fo_quad_sim.cli.graph import cmd_bench_graph


#: Runs of one law that bench (b) steps as one batch, at least.
BENCH_BATCH = 64


def cmd_bench(args: argparse.Namespace) -> int:
    """Where the time goes, measured now on this machine.

    (a) controller step cost, (b) in-process steps per second single-run and batched,
    (c) wall time of the paper's grids, (d) the node graph's real-time factor, (e) reading a
    bag's odometry as columns against decoding each message, (f) writing a bag's messages.
    """
    from fo_quad_msgs.codec import observe_state
    from fo_quad_sim.model.scenario import Scenario
    from fo_quad_sim.model.trajectories import Helix
    from fo_quad_sim.run.batch import simulate_batch
    from fo_quad_sim.run.runner import build_controllers, simulate
    from fo_quad_sim.study.sweep import LAWS, grid_runs, run_specs

    out: Dict[str, Any] = {"controllers": {}, "machine": {"cpus": os.cpu_count()}}
    traj = Helix()
    secs = float(args.batch_seconds)
    if not (math.isfinite(secs) and 0 < secs <= 600):
        raise ConfigError(f"--batch-seconds must be in (0, 600] s, got {args.batch_seconds!r}")
    if not 1 <= args.steps <= 10_000_000:
        raise ConfigError(f"--steps must be in 1..1e7, got {args.steps!r}")
    n_steps = int(round(secs / 1e-3))
    grid = grid_runs("ABCD")
    unique = {(g.controller, g.beta, g.payload, g.tau): g for g in grid}
    for name, (law, gains) in LAWS.items():     # rbf_adfobc: our variant; rbf_adfobc_stable beside it
        sc = Scenario(controller=law, gains=gains, duration=1.0)
        pos, att = build_controllers(sc)
        pos.reset()
        att.reset()
        log = simulate(sc.with_(duration=args.steps * sc.control_dt, tau=0.0))
        states = [observe_state(x) for x in log.x]
        t0 = time.perf_counter()
        for k, x in enumerate(states):
            t = k * sc.control_dt
            cmd = pos.step(t, x, traj(t))
            att.step(t, x, cmd.setpoint)
        per = (time.perf_counter() - t0) / len(states) * 1e6
        runs = [g.scenario(duration=secs, window=(0.0, secs)) for g in unique.values() if g.controller == name]
        # at least BENCH_BATCH runs a law: its grid runs, then its first run at other payloads and delays
        more = [runs[0].with_(payload=6.0 * i / 7, tau=0.01 * j) for j in range(8) for i in range(8)]
        runs += more[:max(0, BENCH_BATCH - len(runs))]
        simulate_batch([r.with_(duration=0.05, window=(0.0, 0.05)) for r in runs[:2]])   # warm caches, compile
        t0 = time.perf_counter()
        one = simulate(runs[0])
        single = len(one.t) / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        logs = simulate_batch(runs)
        batched = sum(len(lg.t) for lg in logs) / (time.perf_counter() - t0)   # the steps each run took
        out["controllers"][name] = {"step_us": round(per, 1), "single_steps_per_s": round(single),
                                    "single_real_time_factor": round(single * 1e-3, 2),
                                    "batch_runs": len(runs), "batched_run_steps_per_s": round(batched),
                                    "batched_speedup": round(batched / single, 2)}
    if not args.no_paper:
        from fo_quad_sim.study.sweep import ensemble_specs

        t0 = time.perf_counter()
        run_specs(grid, jobs=2)
        wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_specs(grid + ensemble_specs(8), jobs=2, margin_controllers=tuple(LAWS))
        full = time.perf_counter() - t0
        per_run = sum(30.0 * 1e3 / out["controllers"][c]["single_steps_per_s"] for c, *_ in unique)
        out["paper"] = {"runs": len(unique), "grid_wall_s": round(wall, 1), "jobs": 2,
                        "with_margins_and_ensemble_wall_s": round(full, 1),
                        "per_run_estimate_s": round(per_run, 1), "speedup_vs_per_run": round(per_run / wall, 2)}
    if not args.no_graph:
        import io
        from contextlib import redirect_stdout
        buf = io.StringIO()
        with redirect_stdout(buf):
            cmd_bench_graph(argparse.Namespace(duration=10.0, controller="lqr", json=True, no_floor=False, repeat=1,
                                               foxglove=0, realtime=0, control_dt=0.004))
        out["graph"] = json.loads(buf.getvalue())
    out["bag_reading"] = bench_bag_reading(n_steps)
    out["bag_writing"] = bench_bag_writing(max(n_steps, 20_000))
    if args.json:
        print(strict_json(out))
        return 0
    print(f"(a) per control step (both loops), scalar path:  [{out['machine']['cpus']} CPUs]")
    for name, r in out["controllers"].items():
        print(f"      {name:17s} {r['step_us']:8.1f} us")
    print(f"(b) in-process closed loop, 1 ms steps, {secs:g} s runs:")
    for name, r in out["controllers"].items():
        print(f"      {name:17s} single {r['single_steps_per_s']:7d} steps/s (RTF {r['single_real_time_factor']:.2f}x)"
              f"   batched x{r['batch_runs']:<3d} {r['batched_run_steps_per_s']:8d} run-steps/s"
              f"   speed-up {r['batched_speedup']:.2f}x")
    if "paper" in out:
        pp = out["paper"]
        print(f"(c) fo-quad paper grids A-D ({pp['runs']} runs x 30 s, {pp['jobs']} jobs): "
              f"{pp['grid_wall_s']:.1f} s wall;"
              f" one run at a time would take ~{pp['per_run_estimate_s']:.0f} s ({pp['speedup_vs_per_run']:.1f}x);\n"
              f"    with the {len(LAWS)} delay margins and the {len(ensemble_specs(8))}-run round-off ensemble "
              f"(the `paper` default): "
              f"{pp['with_margins_and_ensemble_wall_s']:.1f} s")
    if "graph" in out:
        g = out["graph"]
        print(f"(d) node graph (lqr, 10 s, lockstep): processes {g['processes_real_time_factor']:.2f}x, composed "
              f"{g['composed_real_time_factor']:.2f}x real time")
    br = out["bag_reading"]
    print(f"(e) a bag's odometry, {br['messages']} messages (what analyze reads): as columns {br['columns_ms']:.1f} ms,"
          f" decoded one by one {br['decoded_ms']:.1f} ms ({br['speedup']:.1f}x)")
    bw = out["bag_writing"]
    print(f"(f) writing {bw['messages']} messages of {bw['message_bytes']} bytes to MCAP (zstd chunks): the "
          f"recorder's BagWriter {bw['recorder_us']:.2f} us a message ({bw['recorder_over_mcap']:.2f}x the bare mcap "
          f"Writer's {bw['mcap_us']:.2f} us), rosbags' Writer.write {bw['rosbags_us']:.2f} us")
    return 0
