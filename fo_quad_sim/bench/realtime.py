"""``fo-quad bench-graph --foxglove`` and ``--realtime``: what the live view costs a lockstep run,
and how realtime runs compare with lockstep at their measured delay.
"""

from __future__ import annotations

from typing import Any, Dict

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.jsonio import strict_json
from fo_quad_sim.progress import Bar, wanted

__all__ = ["bench_live", "bench_realtime", "bench_gains", "pin_of"]


def _stepping_rtf(sc, live: bool, pin: str = "auto") -> tuple:
    """One lockstep run over processes: its real-time factor (plant's first to last step) and,
    with ``live``, the share of the odometry a client subscribed to every topic received.
    """
    import shutil
    import socket
    import tempfile

    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.offline.analysis import read_run

    tmp = tempfile.mkdtemp(prefix="fo_quad_bench_")
    client = None
    try:
        port = None
        if live:
            from fo_quad_sim.bench.foxglove_client import LiveClient

            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
            client = LiveClient(f"ws://127.0.0.1:{port}", keep=False).start()
        res = run_graph(sc, bag=f"{tmp}/bag", foxglove=port, pin=pin)
        if res.error:
            raise RuntimeError(res.error)
        run = read_run(f"{tmp}/bag")
        rtf = sc.duration / float(run.plant_status.get("wall_s") or res.wall_time)
        got = None
        if client is not None:
            client.wait_closed(10.0)
            got = client.counts.get("/odom", 0) / max(1, len(run.t))
        return rtf, got
    finally:
        if client is not None:
            client.stop()
        shutil.rmtree(tmp, ignore_errors=True)


def bench_live(args, sc, out) -> int:
    """``bench-graph --foxglove PAIRS``: the live view's cost on lockstep (target: at most 10 %)."""
    import statistics

    pairs = []
    with Bar(2 * args.foxglove, "live view on/off", unit="run", enabled=wanted(args)) as bar:
        for i in range(args.foxglove):
            # Alternate which goes first: a machine that gets busier during the bench loads both.
            order = (False, True) if i % 2 == 0 else (True, False)
            r = {}
            for live in order:
                r[live] = _stepping_rtf(sc, live, pin_of(args))
                bar.to(2 * i + len(r))
            pairs.append({"off_rtf": round(r[False][0], 3), "on_rtf": round(r[True][0], 3),
                          "client_got": round(r[True][1], 4)})
    ratios = [p["on_rtf"] / p["off_rtf"] for p in pairs]
    out.update(pairs=pairs, median_on_over_off=round(statistics.median(ratios), 3),
               slowdown=round(1.0 - statistics.median(ratios), 3))
    if args.json:
        print(strict_json(out))
    else:
        print(f"lockstep at {out['control_rate_hz']} Hz over separate processes, {args.duration:g} s simulated, "
              "recorder on; live view on = fo-quad run --foxglove with a client subscribed to every topic")
        for i, p in enumerate(pairs):
            print(f"  pair {i + 1}: off {p['off_rtf']:.3f}x  on {p['on_rtf']:.3f}x  "
                  f"(client received {100 * p['client_got']:.1f} % of the odometry)")
        print(f"on / off (median of {len(pairs)}): {out['median_on_over_off']:.3f} -> slowdown "
              f"{100 * out['slowdown']:.1f} % (target <= 10 %)")
    return 0


def pin_of(args) -> str:
    """The ``--pin`` of a bench command (``fo-quad bench`` calls bench-graph without one: auto)."""
    return getattr(args, "pin", "auto")


def bench_gains(args) -> Dict[str, Any]:
    """``bench-graph --set FIELD=VALUE ...``: the gains of ``--controller`` (the scenario checks them)."""
    from fo_quad_msgs.yamlio import load_yaml

    gains: Dict[str, Any] = {}
    for item in getattr(args, "sets", None) or []:
        key, sep, text = item.partition("=")
        if not sep or not key or "." in key:
            raise ConfigError(f"--set takes FIELD=VALUE, a field of {args.controller}'s config, got {item!r}")
        gains[key] = load_yaml(text, f"--set {item!r}")
    return gains


def bench_realtime(args, out) -> int:
    """``bench-graph --realtime RUNS``: realtime runs against lockstep at their effective delay.

    Each realtime run (separate processes, recorder on) gives ``fo-quad analyze``'s effective
    thrust delay (tau plus the measured command age, p50); a lockstep run with that delay, to
    the plant step, flies the comparison.  Target: RMSE within 5 %.
    """
    import shutil
    import statistics
    import tempfile

    import numpy as np

    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.model.scenario import Scenario
    from fo_quad_sim.offline.analysis import analyze
    from fo_quad_sim.run.runner import simulate

    sc = Scenario(controller=args.controller, duration=args.duration, payload=2.0, tau=0.05,
                  initial_yaw=float(np.pi), control_dt=args.control_dt, gains=bench_gains(args))
    rows = []
    with Bar(args.realtime, "realtime runs", unit="run", enabled=wanted(args)) as bar:
        for i in range(args.realtime):
            tmp = tempfile.mkdtemp(prefix="fo_quad_bench_rt_")
            try:
                res = run_graph(sc, bag=f"{tmp}/bag", mode="realtime", pin=pin_of(args))
                row: Dict[str, Any] = {"ok": res.ok, "error": res.error or None}
                if res.ok:
                    a = analyze(f"{tmp}/bag")
                    rt = a["realtime"]
                    eff = round(rt["effective_delay_s"]["thrust"]["p50"] / sc.dt) * sc.dt
                    lock = simulate(sc.with_(tau=round(eff, 9))).summary()
                    row.update(rmse=a["rmse"], lockstep_rmse=lock["rmse"], effective_delay_s=round(eff, 6),
                               torque_age_p99_s=rt["command_age_s"]["torque"]["p99"],
                               deadline_misses=rt["deadline_misses"],
                               ratio=None if not lock["rmse"] else round(a["rmse"] / lock["rmse"], 4))
                rows.append(row)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            bar.to(i + 1)
    ratios = [r["ratio"] for r in rows if r.get("ratio")]
    out.update(mode="realtime", control_dt=sc.control_dt, controller=sc.controller, gains=dict(sc.gains), runs=rows,
               median_ratio=round(statistics.median(ratios), 4) if ratios else None,
               within_5_percent=sum(1 for q in ratios if abs(q - 1.0) <= 0.05))
    if args.json:
        print(strict_json(out))
    else:
        with_gains = "".join(f" {k}={v}" for k, v in sc.gains.items())
        print(f"realtime at {1 / sc.control_dt:g} Hz over separate processes, {sc.controller}{with_gains}, payload 2, "
              f"tau 0.05 s, yaw pi, {args.duration:g} s; lockstep at the effective thrust delay (p50)")
        for i, r in enumerate(rows):
            if not r["ok"]:
                print(f"  run {i + 1}: failed: {r['error']}")
                continue
            print(f"  run {i + 1}: RMSE {r['rmse']:.4f} m, lockstep at {1e3 * r['effective_delay_s']:.0f} ms "
                  f"{r['lockstep_rmse']:.4f} m, ratio {r['ratio']:.3f}; torque commands "
                  f"{1e3 * r['torque_age_p99_s']:.0f} ms old at p99, {r['deadline_misses']} deadline misses")
        print(f"within 5 % of lockstep: {out['within_5_percent']} of {len(rows)} runs "
              f"(median ratio {out['median_ratio']})")
    return 0 if rows and all(r["ok"] for r in rows) else 1


