"""The report of ``fo-quad paper``: every table in the paper's layout, figures, claims, margins."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Dict, List, Optional

from fo_quad_msgs.jsonio import strict_json
from fo_quad_sim.study import paper
from fo_quad_sim.study.sweep import BETAS, CELLS_CD, LAWS, RBF_LAWS

__all__ = ["write_report", "claims"]

U = ("u1", "u2", "u3", "u4")
#: How the report names each law label.
NAMES = {"fopid": "FOPID", "lqr": "LQR", "rbf_adfobc": "RBF-ADFOBC, ours (predictor)",
         "rbf_adfobc_stable": "RBF-ADFOBC, stable"}
D_LAWS = ("fopid", "lqr") + RBF_LAWS


def _val(res: Dict[str, Any], key: str, what: str) -> Optional[float]:
    s = res.get(key)
    if s is None or not s.get("stable"):
        return None
    if what == "rmse":
        return s["rmse"]
    return s["u_rms"][int(what[1]) - 1]


def _fmt(v: Optional[float], pub: Optional[float], have_run: bool) -> str:
    if not have_run:
        return "–"
    if v is None:
        return "unstable"
    if pub is None:
        return f"{v:.4f}"
    return f"{v:.4f} ({pub:.4f}, {100 * (v - pub) / pub:+.1f} %)"


def _grid_table(res, grid, rows, what, published=None):
    """rows: list of (label, payload, tau); published: {payload: {beta: value}} or None.

    One row per cell and RBF-ADFOBC variant that has runs (ours, then ``stable``).
    """
    head = ["row", "law"] + [f"beta={b:g}" for b in BETAS]
    md = ["| " + " | ".join(["payload, τ", "law"] + [f"β = {b:g}" for b in BETAS]) + " |",
          "|" + "---|" * (len(BETAS) + 2)]
    rows_csv = []
    for label, pl, tau in rows:
        for law in RBF_LAWS:
            keys = [f"{grid}/{law}/{b:g}/{pl:g}/{tau:g}" for b in BETAS]
            if not any(k in res for k in keys):
                continue
            cells, raw = [], []
            for b, key in zip(BETAS, keys):
                v = _val(res, key, what)
                pub = published[pl][b] if published else None
                cells.append(_fmt(v, pub, key in res))
                raw.append("" if v is None else v)
            md.append(f"| {label} | {NAMES[law]} | " + " | ".join(cells) + " |")
            rows_csv.append([label, law] + raw)
    return md, head, rows_csv


def _write_csv(path: Path, head, rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        w.writerows(rows)


def claims(res: Dict[str, Any], margins: Dict[str, Any]) -> List[str]:
    """The paper's qualitative claims (Section 5), each judged on our numbers, in words,
    for every RBF-ADFOBC variant that ran (ours and ``stable``).
    """
    out = []
    for law in RBF_LAWS:
        name = NAMES[law]
        for pl in (0.0, 2.0, 4.0, 6.0):
            r = {b: _val(res, f"A/{law}/{b:g}/{pl:g}/0", "rmse") for b in BETAS}
            finite = {b: v for b, v in r.items() if v is not None}
            if not finite:
                continue
            best = min(finite, key=finite.get)
            rises = r[0.9] is None or (r[0.5] is not None and r[0.9] > r[0.5])
            falls = r[-0.9] is not None and r[0.5] is not None and r[-0.9] > r[0.5]
            verdict = "holds" if best in (0.1, 0.5) and rises and falls else "does not hold"
            flat = len({round(v, 12) for v in finite.values()}) == 1
            out.append(f"{name}, grid A, payload {pl:g}: 'RMSE falls as β rises from −0.9 to 0.1–0.5 and rises "
                       f"at 0.9' {verdict}: "
                       + ("every β gives the same RMSE (the fractional term is off by default) "
                          f"{finite[best]:.4f} m." if flat else
                          f"minimum at β = {best:g} ({finite[best]:.4f} m); β = −0.9 {_s(r[-0.9])}, "
                          f"β = 0.5 {_s(r[0.5])}, β = 0.9 {_s(r[0.9])}."))
        key = f"C/{law}/0.9/4/0.1"
        if key in res:
            st = res[key]["stable"]
            out.append(f"{name}, grid C, (d3 = 4, τ = 0.10), β = 0.9: the paper says it loses stability; this one is "
                       f"{'stable, so the claim does not hold' if st else 'unstable, so the claim holds'}.")
    d = {(c, pl, tau): _val(res, f"D/{c}/0.5/{pl:g}/{tau:g}", "rmse") for c in D_LAWS for pl, tau in CELLS_CD}
    for law in RBF_LAWS:
        if not all(f"D/{law}/0.5/{pl:g}/{tau:g}" in res for pl, tau in CELLS_CD):
            continue
        gains_f, gains_l = [], []
        for pl, tau in CELLS_CD:
            r, f, lq = d[(law, pl, tau)], d[("fopid", pl, tau)], d[("lqr", pl, tau)]
            if None not in (r, f, lq):
                gains_f.append(100 * (f - r) / f)
                gains_l.append(100 * (lq - r) / lq)
        if gains_f:
            ok = min(gains_f) >= 32 and min(gains_l) >= 6 and len(gains_f) == len(CELLS_CD)
            out.append(f"{NAMES[law]}, grid D: 'RBF-ADFOBC (β = 0.5) beats FOPID by ≥ 32 % and LQR by ≥ 6 % in "
                       f"RMSE' {'holds' if ok else 'does not hold'}: improvement over FOPID {min(gains_f):+.1f} to "
                       f"{max(gains_f):+.1f} %, over LQR {min(gains_l):+.1f} to {max(gains_l):+.1f} % "
                       "(negative = worse)" + ("" if len(gains_f) == len(CELLS_CD) else
                                               f"; unstable on {len(CELLS_CD) - len(gains_f)} cells") + ".")
    if any(f"D/lqr/0.5/{pl:g}/{tau:g}" in res for pl, tau in CELLS_CD):
        rel = {}
        for c in D_LAWS:
            inc = [d[(c, pl, 0.10)] / d[(c, pl, 0.05)] - 1 for pl in (2.0, 4.0)
                   if d[(c, pl, 0.10)] is not None and d[(c, pl, 0.05)] is not None]
            if inc or c in ("fopid", "lqr"):
                rel[c] = max(inc) if inc else math.inf
        worst = max(rel, key=rel.get)
        out.append(f"Grid D: 'LQR degrades most with delay' {'holds' if worst == 'lqr' else 'does not hold'}: "
                   "RMSE increase from τ = 0.05 to 0.10 s, worst payload: "
                   + ", ".join(f"{NAMES[c]} {100 * v:+.1f} %" for c, v in rel.items()) + ".")
    for c, m in margins.items():
        fails = m.get("failing") or []
        spans = ", ".join(f"{a:.3f}" if a == b else f"{a:.3f}–{b:.3f}" for a, b in fails)
        out.append(f"Delay margin of {NAMES.get(c, c)} (payload 2, RMSE within 2× of τ = 0, first failure on a "
                   f"scan of every 1 ms delay to 0.5 s): "
                   + (f"{m['margin']:.3f} s" if m["margin"] is not None else "none (unstable at τ = 0)")
                   + (f"; failing scan delays {spans} s" if fails else "; no scan delay failed")
                   + (" (not monotone)" if len(fails) > 1 else "") + ".")
    return out


def _s(v):
    return "unstable" if v is None else f"{v:.4f} m"


def _figures(traces: Dict[str, Any], out: Path, res: Optional[Dict[str, Any]] = None) -> List[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    groups = {}
    for law in RBF_LAWS:
        sfx = "" if law == "rbf_adfobc" else "_stable"
        groups.update({
            f"fig3_grid_a_tracks{sfx}": [k for k in traces if k.startswith(f"A/{law}/") and k.endswith("/2/0")],
            f"fig5_grid_b_tracks{sfx}": [k for k in traces if k.startswith(f"B/{law}/") and k.endswith("/0.05")],
            f"fig7_grid_c_tracks{sfx}": [k for k in traces if k.startswith(f"C/{law}/") and k.endswith("/2/0.05")],
        })
    groups["fig9_grid_d_tracks"] = [k for k in traces if k.startswith("D/") and k.endswith("/2/0.05")]
    for name, keys in groups.items():
        if not keys:
            continue
        fig, ax = plt.subplots(1, 2, figsize=(11, 4.5))
        ref = traces[keys[0]]["ref"]
        ax[0].plot([r[0] for r in ref], [r[1] for r in ref], "k--", lw=1, label="reference")
        for k in sorted(keys):
            tr = traces[k]
            lab = k.split("/")[1] + (f" β={k.split('/')[2]}" if not k.startswith("D/") else "")
            ax[0].plot([p[0] for p in tr["pos"]], [p[1] for p in tr["pos"]], lw=0.8, label=lab)
            err = [math.dist(p, r) for p, r in zip(tr["pos"], tr["ref"])]
            ax[1].plot(tr["t"], err, lw=0.8, label=lab)
        ax[0].set_xlabel("x [m]")
        ax[0].set_ylabel("y [m]")
        ax[0].set_aspect("equal", adjustable="datalim")
        ax[0].legend(fontsize=7)
        ax[1].set_xlabel("t [s]")
        ax[1].set_ylabel("|p − p_d| [m]")
        ax[1].set_yscale("log")
        ax[1].grid(alpha=0.3)
        cell = keys[0].split("/")
        who = "" if name.startswith("fig9") else f" ({NAMES[cell[1]]})"
        fig.suptitle(f"{name.split('_', 1)[1].replace('_', ' ')}{who}: payload {cell[3]}, τ = {cell[4]} s")
        fig.tight_layout()
        path = out / f"{name}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path.name)
    # Figures 4, 6, 8: RBF-ADFOBC's control inputs per cell, one line per beta (unstable runs left out).
    grids = {}
    for law in RBF_LAWS:
        sfx = "" if law == "rbf_adfobc" else "_stable"
        grids.update({f"fig4_grid_a_controls{sfx}": ("A", law, [(pl, 0.0) for pl in (0.0, 2.0, 4.0, 6.0)]),
                      f"fig6_grid_b_controls{sfx}": ("B", law, [(0.0, 0.05), (0.0, 0.10)]),
                      f"fig8_grid_c_controls{sfx}": ("C", law, list(CELLS_CD))})
    for name, (grid, law, cells) in grids.items():
        cols = [(pl, tau, sorted((k for k in traces if k.startswith(f"{grid}/{law}/")
                                  and k.endswith(f"/{pl:g}/{tau:g}")),
                                 key=lambda k: float(k.split("/")[2]))) for pl, tau in cells]
        cols = [c for c in cols if c[2]]
        if not cols:
            continue
        fig, axes = plt.subplots(4, len(cols), figsize=(3.6 * len(cols), 8), sharex=True, squeeze=False)
        for j, (pl, tau, keys) in enumerate(cols):
            dropped = []
            for k in keys:
                beta = k.split("/")[2]
                if res is not None and not res.get(k, {}).get("stable", True):
                    dropped.append(beta)
                    continue
                tr = traces[k]
                color = f"C{BETAS.index(float(beta)) % 10}" if float(beta) in BETAS else None
                for i in range(4):
                    axes[i][j].plot(tr["t"], [u[i] for u in tr["u"]], lw=0.7, color=color, label=f"β={beta}")
            axes[0][j].set_title(f"payload {pl:g}, τ = {tau:g} s" + (f"\nunstable: β = {', '.join(dropped)}"
                                                                      if dropped else ""), fontsize=9)
            axes[3][j].set_xlabel("t [s]")
        for i, u in enumerate(("u1 [N]", "u2 [N m]", "u3 [N m]", "u4 [N m]")):
            axes[i][0].set_ylabel(u)
        from matplotlib.lines import Line2D

        fig.legend([Line2D([], [], color=f"C{i}") for i in range(len(BETAS))], [f"β = {b:g}" for b in BETAS],
                   loc="upper right", fontsize=7, ncol=len(BETAS))
        fig.suptitle(f"{name.split('_')[0]}: {NAMES[law]} control inputs, grid {grid}", x=0.25)
        fig.tight_layout()
        fig.savefig(out / f"{name}.png", dpi=90)
        plt.close(fig)
        files.append(f"{name}.png")
    d = [k for k in traces if k.startswith("D/") and k.endswith("/2/0.05")]
    if d:
        fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
        for k in sorted(d):
            tr = traces[k]
            for i in range(4):
                axes[i].plot(tr["t"], [u[i] for u in tr["u"]], lw=0.8, label=k.split("/")[1])
        for i, u in enumerate(("u1 [N]", "u2 [N m]", "u3 [N m]", "u4 [N m]")):
            axes[i].set_ylabel(u)
        axes[0].legend(fontsize=7)
        axes[3].set_xlabel("t [s]")
        fig.suptitle("fig10: control inputs, payload 2, τ = 0.05 s")
        fig.tight_layout()
        fig.savefig(out / "fig10_grid_d_controls.png", dpi=100)
        plt.close(fig)
        files.append("fig10_grid_d_controls.png")
    return files


def write_report(res: Dict[str, Any], traces: Dict[str, Any], margins: Dict[str, Any], out_dir: str | Path,
                 *, wall_time: float, duration: float = 30.0,
                 ensemble: Optional[Dict[str, Any]] = None, extra: Optional[Dict[str, Any]] = None) -> Dict[str, Any]:
    """Write ``report.md``, one CSV per table, ``results.json`` and the figures; return the JSON object.

    ``extra`` adds top-level fields to that object (and so to ``results.json``).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = ["# fo_quad reproduction of the paper's tables", "",
          f"{len(res)} runs" + (f", {sum(len(e['rmse']) - 1 for e in ensemble.values())} round-off runs"
                                if ensemble else "") + (f", {len(margins)} delay-margin searches" if margins else "")
          + f": {wall_time:.1f} s wall. Cells show ours (paper, difference) where the paper "
          "publishes the value; Tables 8–17 are withheld from our copy and show ours only. "
          f"Helix, {duration:g} s, 1 ms plant and control steps, RMSE over 0–{min(30.0, duration):g} s; "
          "LQR starts at yaw 0, "
          "FOPID at yaw π (the conventions that reproduce Table 19, docs/findings.md).", ""]
    specs = [
        ("A", [(f"{pl:g}, 0", pl, 0.0) for pl in (0.0, 2.0, 4.0, 6.0)], 3),
        ("B", [(f"0, {tau:g}", 0.0, tau) for tau in (0.05, 0.10)], 8),
        ("C", [(f"{pl:g}, {tau:g}", pl, tau) for pl, tau in CELLS_CD], 13),
    ]
    for grid, rows, first in specs:
        if not any(k.startswith(f"{grid}/") for k in res):
            continue
        for i, what in enumerate(("rmse",) + U):
            num = first + i
            pub = None
            if grid == "A":
                pub = paper.TABLE3_RMSE if what == "rmse" else paper.TABLE4_7_URMS[int(what[1])]
            title = "RMSE [m]" if what == "rmse" else f"RMS of {what} over 0–30 s"
            table, head, rows_csv = _grid_table(res, grid, rows, what, pub)
            md += [f"## Table {num}: grid {grid}, {title}", ""] + table + [""]
            _write_csv(out / f"table{num}.csv", head, rows_csv)
    if any(k.startswith("D/") for k in res):
        laws = [c for c in D_LAWS if any(f"D/{c}/0.5/{pl:g}/{tau:g}" in res for pl, tau in CELLS_CD)]
        md += ["## Table 19: grid D, RMSE [m]", "",
               "Both RBF-ADFOBC columns at β = 0.5, each beside the paper's RBF-ADFOBC value.", "",
               "| payload, τ | " + " | ".join(NAMES[c] for c in laws) + " |", "|---" * (len(laws) + 1) + "|"]
        rows19, rows20 = [], []
        for pl, tau in CELLS_CD:
            cells, raw = [], []
            for c in laws:
                key = f"D/{c}/0.5/{pl:g}/{tau:g}"
                v = _val(res, key, "rmse")
                cells.append(_fmt(v, paper.TABLE19_RMSE[LAWS[c][0]][(pl, tau)], key in res))
                raw.append("" if v is None else v)
            md.append(f"| {pl:g}, {tau:g} | " + " | ".join(cells) + " |")
            rows19.append([f"{pl:g}, {tau:g}"] + raw)
        _write_csv(out / "table19.csv", ["payload, tau"] + laws, rows19)
        md += ["", "## Table 20: grid D, RMS of u1..u4 over 0–30 s", "",
               "| payload, τ | law | u1 | u2 | u3 | u4 |", "|---|---|---|---|---|---|"]
        for pl, tau in CELLS_CD:
            for c in laws:
                key = f"D/{c}/0.5/{pl:g}/{tau:g}"
                pub = paper.TABLE20_URMS[LAWS[c][0]][(pl, tau)]
                vals = [_val(res, key, u) for u in U]
                md.append(f"| {pl:g}, {tau:g} | {NAMES[c]} | " + " | ".join(_fmt(v, p, key in res)
                                                                            for v, p in zip(vals, pub)) + " |")
                rows20.append([f"{pl:g}, {tau:g}", c] + ["" if v is None else v for v in vals])
        _write_csv(out / "table20.csv", ["payload, tau", "law"] + list(U), rows20)
    if ensemble:
        n = max(len(e["rmse"]) for e in ensemble.values())
        off = next(iter(ensemble.values()))["offset_m"]
        md += ["", "## Round-off sensitivity (grid D)", "",
               f"Each run {n} times, started k·{off:g} m off in x (k = 0..{n - 1}); k = 0 is the run above. "
               "The spread is (max − min)/min of the stable RMSEs: the digits beyond it mean nothing.", "",
               "| payload, τ | law | RMSE min | RMSE max | spread | unstable |", "|---|---|---|---|---|---|"]
        rows_e = []
        for pl, tau in CELLS_CD:
            for c in D_LAWS:
                e = ensemble.get(f"D/{c}/0.5/{pl:g}/{tau:g}")
                if e is None:
                    continue
                md.append(f"| {pl:g}, {tau:g} | {NAMES[c]} | {_s(e['min'])} | {_s(e['max'])} | "
                          + ("—" if e["spread"] is None else f"{100 * e['spread']:.2g} %")
                          + f" | {e['unstable']}/{len(e['rmse'])} |")
                rows_e.append([f"{pl:g}, {tau:g}", c, e["min"], e["max"], e["spread"], e["unstable"]])
        _write_csv(out / "roundoff.csv", ["payload, tau", "law", "rmse_min", "rmse_max", "spread", "unstable"],
                   rows_e)
    verdicts = claims(res, margins)
    md += ["", "## The paper's claims, on our numbers", ""] + [f"- {v}" for v in verdicts]
    figs = _figures(traces, out, res) if traces else []
    if figs:
        md += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figs]
    (out / "report.md").write_text("\n".join(md) + "\n")
    obj = {"runs": res, "margins": margins, "claims": verdicts, "wall_time": wall_time, "figures": figs}
    if ensemble:
        obj["roundoff"] = ensemble
    obj.update(extra or {})
    (out / "results.json").write_text(strict_json(obj, indent=1, default=str))
    return obj
