"""The report of a Monte Carlo study: ``report.md``, ``results.json``, ``runs.csv``, the figures
and the worst cases as scenario files.
"""

from __future__ import annotations

import shlex
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from fo_quad_msgs.errors import ConfigError
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.study.montecarlo import (CSV_COLUMNS, FACTORS, MonteCarloConfig, _flat, worst_cases)

__all__ = ["write_report", "check_report_paths"]


def _figures(cfg: MonteCarloConfig, rows: Sequence[Dict[str, Any]], out) -> List[str]:
    """``cdf_rmse.png`` (RMSE of the stable runs, per law) and ``scatter.png`` (RMSE against each
    sampled factor; an unstable run is a cross at the top of its panel).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {law: f"C{i}" for i, law in enumerate(cfg.laws)}
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for law in cfg.laws:
        v = np.sort([r["rmse"] for r in rows if r["law"] == law and r["stable"]])
        n = sum(1 for r in rows if r["law"] == law)
        if len(v):
            # the curve ends at the success rate: the unstable runs never reach any RMSE
            ax.step(v, np.arange(1, len(v) + 1) / n, where="post", color=colors[law],
                    label=f"{law} ({len(v)}/{n} stable)")
    ax.set_xscale("log")
    ax.set_xlabel("RMSE [m]")
    ax.set_ylabel("fraction of samples with RMSE <= x")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"RMSE distribution, {cfg.samples} samples")
    fig.tight_layout()
    fig.savefig(out / "cdf_rmse.png", dpi=110)
    plt.close(fig)

    shown = [f for f in FACTORS if len({r[f] for r in rows}) > 1] or list(FACTORS[:1])   # the factors sampled
    nrow = -(-len(shown) // 3)
    fig, axes = plt.subplots(nrow, 3, figsize=(11, 3 * nrow), sharey=True, squeeze=False)
    for ax in axes.flat[len(shown):]:
        ax.set_visible(False)
    ok = [r["rmse"] for r in rows if r["stable"]]
    top = (max(ok) * 2.0) if ok else 1.0
    for ax, factor in zip(axes.flat, shown):
        for j, law in enumerate(cfg.laws):
            st = [r for r in rows if r["law"] == law and r["stable"]]
            un = [r for r in rows if r["law"] == law and not r["stable"]]
            ax.scatter([r[factor] for r in st], [r["rmse"] for r in st], s=8, color=colors[law], alpha=0.6,
                       label=law)
            if un:   # each law's unstable runs on a line of its own above the stable ones
                ax.scatter([r[factor] for r in un], [top * 1.5 ** j] * len(un), s=18, marker="x",
                           color=colors[law])
        ax.set_xlabel(factor)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("RMSE [m] (x, top: unstable)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("RMSE against each sampled factor")
    fig.tight_layout()
    fig.savefig(out / "scatter.png", dpi=100)
    plt.close(fig)
    return ["cdf_rmse.png", "scatter.png"]


def _gain(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_gain(x) for x in v) + "]"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _fmt(v: Optional[float]) -> str:
    return "—" if v is None else f"{v:.4g}"


def check_report_paths(out_dir) -> None:
    """Refuse, before any run, an ``out_dir`` whose report paths are taken by the wrong kind of
    entry (``worst`` a file, ``report.md`` or ``runs.csv`` a folder, ...).
    """
    from pathlib import Path

    out = Path(out_dir)
    if (out / "worst").exists() and not (out / "worst").is_dir():
        raise ConfigError(f"--out {out_dir}: {out / 'worst'} is a file, where the worst cases' folder goes")
    for name in ("report.md", "results.json", "runs.csv", "study.json", "cdf_rmse.png", "scatter.png"):
        if (out / name).is_dir():
            raise ConfigError(f"--out {out_dir}: {out / name} is a folder, where the study writes its {name}")


def write_report(cfg: MonteCarloConfig, summary: Dict[str, Any], rows: Sequence[Dict[str, Any]],
                 by_name: Mapping[str, Scenario], out_dir, *, wall_time: Optional[float] = None,
                 losses: Optional[Mapping[str, Any]] = None) -> Dict[str, Any]:
    """Write the study's report into ``out_dir``.

    Parameters
    ----------
    cfg : MonteCarloConfig
        The study.
    summary, rows, by_name
        What :func:`run_montecarlo` returned.
    out_dir : str or Path
        The folder: ``report.md``, ``results.json``, ``runs.csv``, the figures and
        ``worst/<law>_<k>.yaml`` (scenario files ``fo-quad sim --config`` replays exactly).
    wall_time : float, optional
        The study's wall time [s], for the report.
    losses : dict, optional
        :func:`~fo_quad_sim.study.losses.explain_losses`'s result: a section of the report and
        ``losses`` in ``results.json``.

    Returns
    -------
    dict
        The summary with the files written.
    """
    from pathlib import Path

    import yaml

    from fo_quad_msgs.jsonio import strict_json
    from fo_quad_sim.study.outdir import csv_rows, fsync_write

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "worst").mkdir(exist_ok=True)
    for f in (out / "worst").glob("*.yaml"):
        f.unlink()
    worst = worst_cases(cfg, rows)
    files = {}
    for law, picked in worst.items():
        files[law] = []
        for k, r in enumerate(picked, 1):
            path = out / "worst" / f"{law}_{k}.yaml"
            sc = by_name[r["run"]].to_dict()
            head = (f"# fo-quad montecarlo seed {cfg.seed}: {r['run']} "
                    + (f"unstable ({r['cause']})" if not r["stable"] else f"RMSE {r['rmse']:.6g} m")
                    + f"\n# replay: fo-quad sim --config {shlex.quote(path.name)}\n")
            path.write_text(head + yaml.safe_dump({"scenario": sc}, sort_keys=False))
            files[law].append({"file": str(path), "run": r["run"], "stable": r["stable"], "rmse": r["rmse"]})
    figs = _figures(cfg, rows, out)
    fsync_write(out / "runs.csv", csv_rows(CSV_COLUMNS, [_flat(r) for r in rows], header=True))
    obj = dict(summary, worst=files, figures=figs, wall_time=None if wall_time is None else round(wall_time, 2))
    if losses is not None:
        obj["losses"] = dict(losses)
    (out / "results.json").write_text(strict_json(dict(obj, runs=list(rows)), indent=1))
    lines = [f"# Monte Carlo: {cfg.samples} samples, seed {cfg.seed}", "",
             f"Mass factor 1 ± {cfg.mass:g}, each inertia factor 1 ± {cfg.inertia:g}, payload "
             f"{cfg.payload[0]:g}–{cfg.payload[1]:g} m/s², τ {cfg.tau[0]:g}–{cfg.tau[1]:g} s on the thrust, "
             f"gusts on d1–d3 of RMS 0–{cfg.gust:g} m/s²"
             + (f", jitter up to {cfg.jitter[0]:g}–{cfg.jitter[1]:g} s per command" if cfg.jitter[1] > 0 else "")
             + (", measurement noise σ up to " + ", ".join(f"{k} {v:g}" for k, v in cfg.noise.items())
                if cfg.noise else "")
             + f"; {cfg.duration:g} s runs at {cfg.dt:g} s"
             + (f"; {wall_time:.1f} s wall" if wall_time is not None else "") + ".", "",
             "| law | stable | RMSE p50 [m] | p95 | max | u1 RMS p50 [N] | u2 RMS p50 [N m] |",
             "|---|---|---|---|---|---|---|"]
    for law, s in summary["laws"].items():
        q = s["rmse"] or {}
        u1, u2 = s["u_rms"][0] or {}, s["u_rms"][1] or {}
        lines.append(f"| {law} | {s['stable']}/{s['runs']} ({100 * (s['success_rate'] or 0):.1f} %) | "
                     f"{_fmt(q.get('q50'))} | {_fmt(q.get('q95'))} | {_fmt(q.get('max'))} | {_fmt(u1.get('q50'))} | "
                     f"{_fmt(u2.get('q50'))} |")
    if cfg.variants:
        lines += [""] + [f"- {label}: {v['law']} with " + (", ".join(f"{k} = {_gain(g)}" for k, g in v["gains"].items())
                                                            or "its default gains")
                         for label, v in cfg.variants.items()]
    lines += ["", "![RMSE distribution](cdf_rmse.png)", "", "![RMSE against each factor](scatter.png)", "",
              "Worst cases (replay each with `fo-quad sim --config FILE`):", ""]
    for law, picked in files.items():
        for f in picked:
            what = "unstable" if not f["stable"] else f"RMSE {f['rmse']:.4g} m"
            lines.append(f"- {law}: `worst/{Path(f['file']).name}` ({f['run']}, {what})")
    if losses is not None:
        from fo_quad_sim.study.losses import losses_lines

        lines += [""] + losses_lines(losses)
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return obj
