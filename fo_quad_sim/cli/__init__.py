"""``fo-quad``: the project's command line.

``fo-quad sim`` runs one scenario in-process (no ROS needed) and prints a summary,
or one JSON object with ``--json``.  Bad input exits with status 2 and a message
naming the field; an unstable run is a result (``stable: false``) and exits 0.
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

from fo_quad_msgs.errors import FoQuadError
from fo_quad_sim.cli.bench import cmd_bench
from fo_quad_sim.cli.common import sigterm_as_interrupt
from fo_quad_sim.cli.graph import cmd_bench_graph, cmd_run, cmd_soak
from fo_quad_sim.cli.offline import cmd_analyze, cmd_export, cmd_replay, cmd_swap
from fo_quad_sim.cli.sim import cmd_controllers, cmd_sim
from fo_quad_sim.cli.margins import cmd_margin, cmd_variants
from fo_quad_sim.cli.study import cmd_montecarlo, cmd_paper, cmd_tune

__all__ = ["main", "build_parser"]


#: The tables of ``fo-quad variants`` (the keys of :data:`fo_quad_sim.study.variants.TABLES`,
#: named here so that the parser does not import the studies).
VARIANT_TABLES = ("ablation", "attempts", "fractional", "gusts", "mismatch", "rl", "torque_delay")


def _scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE", help="scenario YAML file (default: built-in defaults)")
    p.add_argument("--controller", help="lqr | fopid | rbf_adfobc (both loops)")
    p.add_argument("--variant", choices=("predictor", "stable", "paper"),
                   help="RBF-ADFOBC variant: predictor (ours, default), stable, paper (the literal law)")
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
    run = sub.add_parser("run", help="run the node graph (separate processes), record a bag, analyse it")
    _scenario_args(run)
    run.add_argument("--bag", metavar="DIR", help="bag directory to write (default bags/<time>-<controller>)")
    run.add_argument("--compose", action="store_true", help="all nodes in one process, one executor")
    run.add_argument("--attitude-node", metavar="CMD", dest="attitude_node", default=None,
                     help="a command that starts your own attitude-loop node in place of ours "
                          "(docs/contract.md), e.g. 'python3 examples/attitude_pd/attitude_pd.py'")
    run.add_argument("--position-node", metavar="CMD", dest="position_node", default=None,
                     help="likewise, your own position-loop node in place of ours")
    run.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep", help="plant timing")
    run.add_argument("--timeout", type=float, default=5.0, help="lockstep: seconds to wait for a command")
    run.add_argument("--logs", metavar="DIR", help="keep each node's log in DIR")
    run.add_argument("--pin", default="auto", metavar="PLAN",
                     help="CPUs of the node processes: auto (on a two-CPU machine the plant and the position "
                          "loop on one, the others on the other; elsewhere none), off, or NODE=CPU[+CPU],... ")
    run.add_argument("--foxglove", nargs="?", type=int, const=8765, default=None, metavar="PORT",
                     help="serve the run live over the Foxglove WebSocket protocol on 127.0.0.1:PORT "
                          "(default 8765); connect from Foxglove or Lichtblick")
    an = sub.add_parser("analyze", help="metrics (and plots) of recorded bags, read with rosbags alone")
    an.add_argument("bags", nargs="+", metavar="BAG")
    an.add_argument("--window", default=None, help="metrics window T0:T1 in s (default the bag's, 0:30)")
    an.add_argument("--json", action="store_true", help="JSON: an object for one bag, a list for several")
    an.add_argument("--csv", metavar="FILE", help="also write the comparison table as CSV")
    an.add_argument("--plot", metavar="DIR", help="write figures (3-D track, error, controls, internals)")
    an.add_argument("--svg", action="store_true", help="figures as SVG instead of PNG")
    ex = sub.add_parser("export", help="export a bag to CSV (run.csv, diagnostics_*.csv)")
    ex.add_argument("bag", metavar="BAG")
    ex.add_argument("--csv", metavar="DIR", required=True, help="output directory")
    rp = sub.add_parser("replay", help="republish a bag with its /clock, as ros2 bag play does")
    rp.add_argument("bag", metavar="BAG")
    rp.add_argument("--rate", type=float, default=1.0, help="playback speed factor (> 0)")
    rp.add_argument("--topics", nargs="+", help="only these topics (recorded names, e.g. /odom)")
    rp.add_argument("--loop", action="store_true", help="start over at the end")
    rp.add_argument("--wait-for-subscribers", type=int, default=0, dest="wait_subscribers",
                    help="wait until every graph topic (not the derived viewer topics) has this many "
                         "subscribers before starting")
    sw = sub.add_parser("swap", help="swap the law (and gains) of both loops of a running graph at one step")
    sw.add_argument("law", metavar="LAW", help="lqr | fopid | rbf_adfobc")
    sw.add_argument("--set", nargs="+", default=[], metavar="LAW.FIELD=VALUE", dest="sets",
                    help="gains to set with it, e.g. lqr.r=5 'lqr.q=[1000, 20, 100]'")
    sw.add_argument("--at", type=float, default=None, help="simulated time [s] of the swap (default: now + lead)")
    sw.add_argument("--lead", type=float, default=0.5, help="seconds of simulated time ahead of the graph")
    sw.add_argument("--namespace", default="", help="the graph's namespace (e.g. /uav1)")
    sw.add_argument("--timeout", type=float, default=20.0, help="seconds to find the nodes and see the swap")
    sw.add_argument("--json", action="store_true")
    b = sub.add_parser("bench", help="per-step cost of each controller and in-process speed (benchmark)")
    b.add_argument("--steps", type=int, default=2000, help="control steps timed per controller")
    b.add_argument("--no-graph", action="store_true", help="skip (d), the node graph's real-time factor")
    b.add_argument("--no-paper", action="store_true", help="skip (c), the wall time of the paper's grids A-D")
    b.add_argument("--batch-seconds", type=float, default=3.0, help="simulated seconds of the (b) runs")
    b.add_argument("--json", action="store_true")
    bench = sub.add_parser("bench-graph", help="measure the node graph's lockstep real-time factor")
    bench.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    bench.add_argument("--controller", default="lqr")
    bench.add_argument("--no-floor", action="store_true", help="skip the bare rclpy floor (ping-pong) and its ratios")
    bench.add_argument("--repeat", type=int, default=1, metavar="N",
                       help="N rounds (each: the three graph runs, then the floors); prints every round "
                            "and the medians (each ratio within its round)")
    bench.add_argument("--foxglove", type=int, default=None, metavar="PAIRS",
                       help="instead: PAIRS runs over processes without and with the live view (run --foxglove) "
                            "and a client subscribed to every topic, alternating; prints the slowdown")
    bench.add_argument("--realtime", type=int, default=None, metavar="RUNS",
                       help="instead: RUNS realtime runs, each against lockstep at its effective delay "
                            "(RMSE ratio; target within 5 %%)")
    bench.add_argument("--set", nargs="+", default=[], metavar="FIELD=VALUE", dest="sets",
                       help="gains of --controller for every run (the scenario's gains), e.g. r=3e5 "
                            "'q=[1000, 20, 100]'")
    bench.add_argument("--control-dt", type=float, default=0.004,
                       help="control period of the --realtime runs [s] (default 0.004: 250 Hz)")
    bench.add_argument("--pin", default="auto", metavar="PLAN",
                       help="CPUs of the node processes, as for run (auto, off or NODE=CPU[+CPU],...)")
    bench.add_argument("--json", action="store_true")
    pp = sub.add_parser("paper", help="run the paper's grids A-D and write the report (tables, figures, claims)")
    pp.add_argument("--grids", default="A,B,C,D", help="comma-separated subset of A,B,C,D")
    pp.add_argument("--jobs", type=int, default=2, help="parallel worker processes (local executor)")
    pp.add_argument("--out", default="report", help="report folder")
    pp.add_argument("--executor", choices=("local", "dask"), default="local")
    pp.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler address")
    pp.add_argument("--no-margins", action="store_true", help="skip the delay margins")
    pp.add_argument("--duration", type=float, default=None, help="override the 30 s run length (quick looks)")
    pp.add_argument("--ensemble", type=int, default=8, metavar="N",
                    help="round-off sensitivity: grid D N times, starts 1e-9 m apart (0: skip; default 8)")
    pp.add_argument("--json", action="store_true", help="print results.json to stdout")
    mc = sub.add_parser("montecarlo", help="the laws on the same seeded samples of mismatch, payload, delay and "
                                           "gusts: success rate, RMSE quantiles, plots, worst cases")
    mc.add_argument("--config", metavar="FILE", help="YAML with a montecarlo: mapping (keys as the flags; "
                                                     "see config/montecarlo.yaml)")
    mc.add_argument("--samples", type=int, default=None, help="samples (default 200); every law flies each")
    mc.add_argument("--seed", type=int, default=None, help="seed of the samples (default 0)")
    mc.add_argument("--laws", default=None,
                    help="comma-separated: lqr,fopid,rbf_adfobc[,rbf_adfobc_stable,rbf_adfobc_paper]")
    mc.add_argument("--tuned", metavar="LABEL=FILE", action="append", default=None,
                    help="also fly the law and gains of FILE (the file fo-quad tune writes, or a scenario) "
                         "under LABEL, on the same samples; repeatable")
    mc.add_argument("--duration", type=float, default=None, help="simulated seconds per run (default 30)")
    mc.add_argument("--jobs", type=int, default=2, help="parallel worker processes (local executor)")
    mc.add_argument("--executor", choices=("local", "dask"), default="local")
    mc.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler address")
    mc.add_argument("--out", default="montecarlo", help="report folder (report.md, results.json, runs.csv, "
                                                        "figures, worst/*.yaml)")
    mc.add_argument("--explain-losses", action="store_true",
                    help="fly each lost run again with one factor put back (nominal inertia, no gusts, the delay "
                         "capped, ...) and report what saves it")
    mc.add_argument("--json", action="store_true", help="print the summary as JSON")
    tu = sub.add_parser("tune", help="tune a law's gains on scenarios (differential evolution or PSO); "
                                     "writes a gains file the controller nodes and sim --config load")
    tu.add_argument("--config", required=True, metavar="FILE", help="YAML with a tune: mapping "
                                                                    "(see config/tune_fopid.yaml)")
    tu.add_argument("--optimizer", choices=("de", "pso"), default=None, help="override the file's optimizer")
    tu.add_argument("--generations", type=int, default=None)
    tu.add_argument("--population", type=int, default=None, help="candidates per generation")
    tu.add_argument("--seed", type=int, default=None)
    tu.add_argument("--duration", type=float, default=None, help="override every scenario's duration [s]")
    tu.add_argument("--checkpoint", metavar="FILE", help="JSON written every generation; resumed from if present")
    tu.add_argument("--jobs", type=int, default=2, help="parallel worker processes (local executor)")
    tu.add_argument("--executor", choices=("local", "dask"), default="local")
    tu.add_argument("--scheduler", metavar="ADDRESS", help="dask.distributed scheduler address")
    tu.add_argument("--out", metavar="FILE", help="gains file to write (default <law>_tuned.yaml)")
    tu.add_argument("--json", action="store_true")
    mg = sub.add_parser("margin", help="delay margin on the thrust-path delay, to 1 ms (batched multisection)")
    mg.add_argument("--controller", required=True,
                    help="lqr | fopid | rbf_adfobc (our variant) | rbf_adfobc_stable")
    mg.add_argument("--known-delay", action="store_true",
                    help="rbf_adfobc: tau_hat = the true delay, online estimate off")
    mg.add_argument("--beta", type=float, default=0.5)
    mg.add_argument("--payload", type=float, default=2.0)
    mg.add_argument("--factor", type=float, default=2.0, help="allowed RMSE growth over tau = 0")
    mg.add_argument("--scan", type=float, default=1e-3,
                    help="delay step of the scan [s] (default 0.001: every delay; coarser is faster, may miss "
                         "narrow failures)")
    mg.add_argument("--probes", type=int, default=22,
                    help="delays run together per round of the refinement after a coarse --scan (1: plain "
                         "bisection); the scan itself flies in batches of at most 100 runs")
    mg.add_argument("--jobs", type=int, default=2, help="parallel worker processes the batches are spread over")
    mg.add_argument("--json", action="store_true")
    mg.add_argument("--gains", metavar="YAML", default="{}",
                    help="law parameters changed for every run, a YAML mapping, e.g. '{tau_estimation: false}'")
    va = sub.add_parser("variants", help="a table of RBF-ADFOBC variants: rows change the law, columns the cell "
                                         "(the tables of docs/rbf_adfobc_reproduction.md)")
    va.add_argument("table", choices=VARIANT_TABLES, help="which table")
    va.add_argument("--duration", type=float, help="simulated time of every run [s] (default 30)")
    va.add_argument("--jobs", type=int, default=2, help="parallel worker processes")
    va.add_argument("--out", metavar="FILE", help="also write the Markdown table to FILE")
    va.add_argument("--json", action="store_true")
    so = sub.add_parser("soak", help="long lockstep run: memory of every process and dropped steps (benchmark)")
    so.add_argument("--duration", type=float, default=600.0, help="simulated seconds (default 10 min)")
    so.add_argument("--controller", default="lqr")
    so.add_argument("--json", action="store_true")
    ct = sub.add_parser("controllers", help="list the registered laws (ours and installed plugins')")
    ct.add_argument("--params", action="store_true", help="each law's parameters, defaults, units and ranges")
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``fo-quad``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command in ("run", "soak", "replay", "paper", "bench-graph", "swap", "montecarlo", "tune"):
        sigterm_as_interrupt()
    commands = {"sim": cmd_sim, "run": cmd_run, "bench-graph": cmd_bench_graph, "bench": cmd_bench,
                "soak": cmd_soak, "paper": cmd_paper, "margin": cmd_margin, "analyze": cmd_analyze,
                "export": cmd_export, "replay": cmd_replay, "controllers": cmd_controllers, "swap": cmd_swap,
                "montecarlo": cmd_montecarlo, "tune": cmd_tune, "variants": cmd_variants}
    try:
        if args.command in commands:
            return commands[args.command](args)
    except FoQuadError as exc:  # bad input of any kind: config, bag, graph
        print(f"fo-quad: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fo-quad: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:   # output piped to a reader that left (| head): not an error of ours
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    parser.error(f"unknown command {args.command!r}")
    return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
