"""``fo-quad bench-graph``: the node graph's lockstep speed over processes and composed, against
the bare rclpy floors, the live view's cost, and realtime runs against lockstep.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any, Dict, List

from fo_quad_msgs.contract import NODES
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.jsonio import strict_json
from fo_quad_msgs.spawn import allowed_cpus, cpu_plan, describe_plan
from fo_quad_sim.bench.procstat import SteppingCpu
from fo_quad_sim.bench.realtime import bench_gains, bench_live, bench_realtime, pin_of

__all__ = ["bench_graph", "TARGETS"]


def _bench_round(args: argparse.Namespace, sc) -> Dict[str, Any]:
    """One round of ``bench-graph``: the graph over processes, composed and composed over DDS,
    and (unless ``--no-floor``) the floors, each measured next to the run it is compared with:
    the two-process ping-pong right before and right after the run over processes (their mean
    is its floor; this machine's speed moves by tens of percent within a minute, and their
    ratio, ``floor.drift``, says how much it moved across that run), the one-process floor
    right after the composed runs, then the graph-shaped floor.
    """
    import shutil
    import tempfile

    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.offline.analysis import read_run

    floors = not args.no_floor
    if floors:
        from fo_quad_sim.bench.ros.pingpong import floor_of, graph_shaped_floor, one_process_message_cost, \
            two_process_round_trips
    out: Dict[str, Any] = {}
    # The floors are placed as the graph is: when its node processes are pinned, the ping-pong's
    # two processes each get a CPU of their own (the fastest two processes can go) and the
    # shaped floor's stand-ins the CPUs of their nodes.
    plan = cpu_plan(pin_of(args), NODES)
    cpus = allowed_cpus()
    pair = (frozenset({cpus[0]}), frozenset({cpus[1]})) if plan and len(cpus) >= 2 else None
    round_trips = [two_process_round_trips(3.0, cpus=pair)] if floors else []
    # composed: streams intra-process (what --compose does); composed_dds: the same one
    # process with every message over DDS (FO_QUAD_INTRA_PROCESS=0)
    for label, compose, intra in (("processes", False, None), ("composed", True, True),
                                  ("composed_dds", True, False)):
        tmp = tempfile.mkdtemp(prefix="fo_quad_bench_")
        try:
            # over processes: where the CPU goes while the plant steps
            cpu = None if compose else SteppingCpu(f"{tmp}/logs")
            res = run_graph(sc, bag=f"{tmp}/bag", compose=compose, intra_process=intra, pin=pin_of(args),
                            **({} if cpu is None else {"log_dir": f"{tmp}/logs", "on_start": cpu.on_start}))
            if cpu is not None:
                shares = cpu.result()
                if shares is not None:
                    out["processes_cpu_percent"] = shares
            if res.error:
                raise RuntimeError(f"{label}: {res.error}")
            stepping = float(read_run(f"{tmp}/bag").plant_status.get("wall_s") or res.wall_time)
            out[f"{label}_wall_s"] = round(stepping, 3)
            out[f"{label}_total_wall_s"] = round(res.wall_time, 3)
            out[f"{label}_real_time_factor"] = round(args.duration / stepping, 3)
            if label == "processes" and "processes_cpu_percent" in out:
                # CPU a step: a share of one core over the steps made in each second
                steps_per_s = args.duration / sc.control_dt / stepping
                out["processes_cpu_us_per_step"] = us = {n: round(v / 100.0 / steps_per_s * 1e6, 1)
                                                         for n, v in out["processes_cpu_percent"].items()}
                # what the machine's cores allow at that cost, were every step's work spread over them
                if us["total"] > 0:
                    out["processes_cpu_bound_real_time_factor"] = round(
                        (os.cpu_count() or 1) / (us["total"] * 1e-6) * sc.control_dt, 3)
                # wake-ups a step: a count, which moves far less with the machine's speed than CPU time
                rates = cpu.switch_rates()
                if rates:
                    out["processes_switches_per_step"] = {n: round(v / steps_per_s, 1) for n, v in rates.items()}
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        if label == "processes" and floors:
            round_trips.append(two_process_round_trips(3.0, cpus=pair))
    out["composed_over_processes"] = round(out["composed_real_time_factor"] / out["processes_real_time_factor"], 3)
    if floors:
        # The bare rclpy floor on this machine, now, with the graph's message types, QoS and
        # executor: what the graph's plumbing could reach, and how close it comes.
        before, after = round_trips
        fl = floor_of((before + after) / 2.0, one_process_message_cost(3.0), sc.control_dt)
        fl.update(round_trips_per_s_before=round(before, 1), round_trips_per_s_after=round(after, 1),
                  drift=round(after / before, 3), placed=pair is not None)
        out["floor"] = fl
        out["processes_of_floor"] = round(out["processes_real_time_factor"] / fl["processes_floor_real_time_factor"], 3)
        out["composed_of_floor"] = round(out["composed_real_time_factor"] / fl["composed_floor_real_time_factor"], 3)
        if "processes_cpu_bound_real_time_factor" in out:
            out["processes_cpu_bound_of_floor"] = round(out["processes_cpu_bound_real_time_factor"]
                                                        / fl["processes_floor_real_time_factor"], 3)
        out["composed_dds_of_floor"] = round(out["composed_dds_real_time_factor"]
                                             / fl["composed_floor_real_time_factor"], 3)
        # The same five processes, topics, fan-out and message bytes with nothing computed: the
        # floor of this graph's shape (the ping-pong above has one reader per message, the graph
        # up to four, and two more processes on the same two cores).
        stats: Dict[str, float] = {}
        shaped = graph_shaped_floor(seconds=3.0, stats=stats,
                                    cpus={r: plan[n] for r, n in SHAPE_ROLE_NODE.items() if n in plan})
        out["shaped_floor_steps_per_s"] = round(shaped, 1)
        out["shaped_floor_real_time_factor"] = round(shaped * sc.control_dt, 3)
        out["processes_of_shaped_floor"] = round(out["processes_real_time_factor"] / (shaped * sc.control_dt), 3)
        if "cpu_us_per_step" in stats:
            # what moving a step's messages costs; the graph's CPU a step beyond it is the nodes' own work
            out["shaped_floor_cpu_us_per_step"] = stats["cpu_us_per_step"]
        if "cpu_us_per_step_by_role" in stats:
            # the same for each process, under the name of the node it stands in for
            out["shaped_floor_cpu_us_per_step_by_node"] = {SHAPE_ROLE_NODE[r]: v for r, v in
                                                            stats["cpu_us_per_step_by_role"].items()}
            mine = own_work_by_node(out)
            if mine:
                out["processes_own_work_us_per_step"] = mine
    return out


#: the node each process of the graph-shaped floor stands in for (its role in ``pingpong.SHAPE``)
SHAPE_ROLE_NODE = {"plant": "plant", "reference": "reference", "position": "position_controller",
                   "attitude": "attitude_controller", "recorder": "recorder"}


def own_work_by_node(out: Dict[str, Any]) -> Dict[str, float]:
    """Each node's CPU a step in the graph less that of the process standing in for it in the
    graph-shaped floor (which moves the same messages and computes nothing): the node's own
    work, an estimate (the two ran at different step rates).  Empty without both readings.
    """
    graph_us = out.get("processes_cpu_us_per_step", {})
    floor_us = out.get("shaped_floor_cpu_us_per_step_by_node", {})
    return {n: round(graph_us[n] - v, 1) for n, v in floor_us.items() if n in graph_us}


#: a ping-pong after the run over processes this many times faster or slower than the one before
#: it gets a note under the ratios
DRIFT_WARN = 1.25


def _print_rounds(rounds: List[Dict[str, Any]]) -> None:
    """One line per round: real-time factors and, with the floors, the ratios of that round."""
    floors = "floor" in rounds[0]
    head = f"{'round':>5s} {'processes':>9s} {'composed':>8s} {'over DDS':>8s}"
    if floors:
        head += (f" {'pp floor':>8s} {'drift':>5s} {'proc/floor':>10s} {'comp/floor':>10s} {'shaped':>6s} "
                 f"{'proc/shaped':>11s}")
    print(head)
    for i, r in enumerate(rounds, 1):
        line = (f"{i:5d} {r['processes_real_time_factor']:8.2f}x {r['composed_real_time_factor']:7.2f}x "
                f"{r['composed_dds_real_time_factor']:7.2f}x")
        if floors:
            line += (f" {r['floor']['processes_floor_real_time_factor']:7.2f}x {r['floor']['drift']:5.2f}"
                     f" {r['processes_of_floor']:10.2f} "
                     f"{r['composed_of_floor']:10.2f} {r['shaped_floor_real_time_factor']:5.2f}x "
                     f"{r['processes_of_shaped_floor']:11.2f}")
        print(line)


def _median_round(rounds: List[Dict[str, Any]]) -> Dict[str, Any]:
    """Every number of the rounds as its median (a ratio: the median of the rounds' ratios,
    each taken within its round, so that a machine that drifts between rounds moves both sides).
    """
    import statistics

    def med(values):
        if isinstance(values[0], dict):
            return each(values)
        m = statistics.median(values)
        return round(m, 3) if isinstance(m, float) else m

    def each(dicts):   # a key some rounds lack (a CPU share not measured): the median of the others
        keys = list(dict.fromkeys(k for d in dicts for k in d))
        return {k: med([d[k] for d in dicts if k in d]) for k in keys}

    return each(rounds)


def bench_graph(args: argparse.Namespace) -> int:
    """Lockstep real-time factor of the graph, separate processes and composed, recorder on."""
    from fo_quad_sim.model.scenario import Scenario

    # The helix climbs 0.2 m/s: past 500 s it leaves the default 100 m bound by design, so the bound
    # follows the reference (a soak is about the plumbing, not about a 100 m box).
    sc = Scenario(controller=args.controller, duration=args.duration, gains=bench_gains(args),
                  divergence_bound=max(100.0, 0.2 * args.duration + 100.0))
    out: Dict[str, Any] = {"duration": args.duration, "control_rate_hz": round(1.0 / sc.control_dt)}
    # where the node processes run (a bad --pin fails here, before any run)
    out["cpus"] = {n: sorted(c) for n, c in cpu_plan(pin_of(args), NODES).items()}
    for flag, what in (("foxglove", "PAIRS of runs"), ("realtime", "RUNS")):
        n = getattr(args, flag, None)
        if n is not None and not 1 <= n <= 1000:
            raise ConfigError(f"--{flag} takes {what}: a whole number in 1..1000, got {n}")
    if args.foxglove is not None and args.realtime is not None:
        raise ConfigError("--foxglove and --realtime are two different benchmarks: give one")
    if args.foxglove is not None:
        return bench_live(args, sc, out)
    if args.realtime is not None:
        return bench_realtime(args, out)
    repeat = getattr(args, "repeat", 1)
    if repeat < 1:
        raise ConfigError(f"--repeat must be at least 1, got {repeat}")
    rounds = []
    for i in range(repeat):
        if repeat > 1 and not args.json:
            print(f"round {i + 1} of {repeat} ...", file=sys.stderr, flush=True)
        rounds.append(_bench_round(args, sc))
    out.update(_median_round(rounds))
    out["targets"] = _targets(out, rounds)
    if repeat > 1:
        out["rounds"] = rounds
    if args.json:
        print(strict_json(out))
    else:
        if repeat > 1:
            _print_rounds(rounds)
        print(f"lockstep at {out['control_rate_hz']} Hz, {args.duration:g} s simulated, recorder on "
              "(wall time from the plant's first to last step; start-up excluded)"
              + (f"; medians of {repeat} rounds" if repeat > 1 else ""))
        print(f"separate processes: {out['processes_wall_s']:.2f} s wall, real-time factor "
              f"{out['processes_real_time_factor']:.2f}x")
        print(f"  node processes: {describe_plan(out['cpus'])} (--pin {pin_of(args)})")
        print(f"composed:           {out['composed_wall_s']:.2f} s wall, real-time factor "
              f"{out['composed_real_time_factor']:.2f}x (streams intra-process, as --compose runs)")
        print(f"composed over DDS:  {out['composed_dds_wall_s']:.2f} s wall, real-time factor "
              f"{out['composed_dds_real_time_factor']:.2f}x (FO_QUAD_INTRA_PROCESS=0)")
        print(f"composed / processes: {out['composed_over_processes']:.2f}")
        cpu = out.get("processes_cpu_percent")
        if cpu:
            us = out.get("processes_cpu_us_per_step", {})
            nodes = ", ".join(f"{n} {v:.0f} %" + (f" ({us[n]:.0f} us a step)" if n in us else "")
                              for n, v in sorted(cpu.items(), key=lambda kv: -kv[1]) if n != "total")
            print(f"CPU while stepping, separate processes (% of one core): {nodes}; together {cpu['total']:.0f} % "
                  f"of this machine's {100 * (os.cpu_count() or 1)} %")
            if "processes_cpu_bound_real_time_factor" in out:
                bound = out["processes_cpu_bound_real_time_factor"]
                of = out.get("processes_cpu_bound_of_floor")
                print(f"CPU bound: at {us['total']:.0f} us of CPU a step, {os.cpu_count() or 1} cores allow at most "
                      f"RTF {bound:.2f}x over processes" + (f" ({of:.2f} of the floor below)" if of is not None else "")
                      + ", were every step's work spread evenly over them")
        sw = out.get("processes_switches_per_step")
        if sw:
            nodes = ", ".join(f"{n} {v:.1f}" for n, v in sorted(sw.items(), key=lambda kv: -kv[1]) if n != "total")
            print(f"context switches a step, separate processes (every thread; a count of wake-ups, which moves "
                  f"far less with the machine's speed than CPU time): {nodes}; together {sw['total']:.1f}")
        if "floor" in out:
            fl = out["floor"]
            # one round: the two ping-pongs around its run (the table above has each round's drift)
            around = (f" (the mean of {fl['round_trips_per_s_before']:.0f} right before and "
                      f"{fl['round_trips_per_s_after']:.0f} right after the run over processes)" if repeat == 1 else "")
            print(f"floor (bare rclpy, same types, QoS and executor): {fl['round_trips_per_s']:.0f} round trips/s "
                  f"between two processes{around}"
                  f" -> {fl['processes_floor_steps_per_s']:.0f} steps/s for three hops "
                  f"(RTF {fl['processes_floor_real_time_factor']:.2f}x); {fl['message_cost_us']:.1f} us a message "
                  f"in one process -> {fl['composed_floor_steps_per_s']:.0f} steps/s for seven "
                  f"(RTF {fl['composed_floor_real_time_factor']:.2f}x)")
            if repeat == 1 and not 1 / DRIFT_WARN <= fl["drift"] <= DRIFT_WARN:
                print(f"note: the machine's speed moved during the run over processes (the ping-pong after it ran "
                      f"{fl['drift']:.2f}x the one before): its ratio to the floor is as much the machine's as the "
                      "graph's; --repeat 5 gives medians")
            print(f"graph / floor: processes {out['processes_of_floor']:.2f}, composed {out['composed_of_floor']:.2f}, "
                  f"composed over DDS {out['composed_dds_of_floor']:.2f}")
            print(f"graph-shaped floor (five processes, the graph's topics, fan-out and bytes, nothing computed): "
                  f"{out['shaped_floor_steps_per_s']:.0f} steps/s (RTF {out['shaped_floor_real_time_factor']:.2f}x); "
                  f"processes / shaped floor {out['processes_of_shaped_floor']:.2f}")
            us = out.get("processes_cpu_us_per_step", {}).get("total")
            if "shaped_floor_cpu_us_per_step" in out and us:
                own = us - out["shaped_floor_cpu_us_per_step"]
                print(f"CPU a step: {out['shaped_floor_cpu_us_per_step']:.0f} us to move the messages (the "
                      f"shaped floor), {us:.0f} us in the graph: the nodes' own work {own:.0f} us "
                      f"({own / us:.0%} of it)")
                mine = out.get("processes_own_work_us_per_step")
                if mine:
                    print("the nodes' own work a step (the graph's CPU a step less its stand-in's in the "
                          "shaped floor): " + ", ".join(f"{n} {v:.0f} us" for n, v in
                                                        sorted(mine.items(), key=lambda kv: -kv[1])))
        print("targets: " + "; ".join(
            f"{TARGETS[k][1]} >= {t['target']:g}: {'met' if t['met'] else 'missed'} ({t['value']:.2f}"
            + (f", met in {t['rounds_met']} of {repeat} rounds" if repeat > 1 else "") + ")"
            for k, t in out["targets"].items()))
    return 0


#: the speed targets of lockstep at 1 kHz with the recorder on: key -> (least value, what it is)
TARGETS = {"processes_real_time_factor": (1.5, "RTF over processes"),
           "composed_real_time_factor": (2.5, "RTF composed"),
           "processes_of_floor": (0.7, "processes / floor"),
           "composed_of_floor": (0.7, "composed / floor")}


def _targets(out: Dict[str, Any], rounds: List[Dict[str, Any]]) -> Dict[str, Dict[str, Any]]:
    """Each speed target this bench measured: its value (the median), whether that meets it,
    and in how many rounds it was met.
    """
    return {k: {"target": least, "value": out[k], "met": out[k] >= least,
                "rounds_met": sum(1 for r in rounds if r.get(k, -1.0) >= least)}
            for k, (least, _what) in TARGETS.items() if k in out}

