"""Tables of RBF-ADFOBC variants: each row a change of the law's parameters, each column a
scenario cell (``fo-quad variants TABLE``).

These are the tables of ``docs/rbf_adfobc_reproduction.md``: the attempts that led from the
literal law to the ``stable`` variant, the ablation of our ``predictor`` variant, where the
fractional term helps, and the baselines beside ours where they fly the same cells.  A table is
data (:data:`TABLES`): rows and columns are mappings of scenario fields (``gains`` merged), a
cell is one run or the mean over a few (``over``).  Every run goes through
:func:`~fo_quad_sim.study.sweep.run_scenarios`, so the numbers are the batched runner's, which
are those of :func:`~fo_quad_sim.run.runner.simulate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

from fo_quad_control.params import NOMINAL
from fo_quad_sim.model.scenario import Scenario, scenario_from_mapping
from fo_quad_sim.study.paper import TABLE3_RMSE

__all__ = ["Table", "TABLES", "table_scenarios", "run_table", "markdown"]

Fields = Mapping[str, Any]


@dataclass(frozen=True)
class Table:
    """One table: ``rows`` x ``columns``, each a ``(label, fields)`` pair.

    Attributes
    ----------
    title : str
        What the table shows (its heading).
    base : mapping
        Scenario fields of every run (``gains`` merged with the row's and column's).
    rows, columns : sequence of (str, mapping)
        The row's and the column's scenario fields, applied in that order over ``base``.
    over : sequence of mapping
        A cell is the mean RMSE over these (scenario fields applied last); empty: one run.
    cell : str
        ``rmse_u1``: RMSE and u1 RMS, or the time a run diverged; ``rmse``: the RMSE;
        ``relative``: the mean RMSE, and for every row but the first its change against the
        first row of the same column, in %.
    paper_row : tuple of float, optional
        The paper's values for the columns, printed as the first row.
    """

    title: str
    base: Fields
    rows: Sequence[Tuple[str, Fields]]
    columns: Sequence[Tuple[str, Fields]]
    over: Sequence[Fields] = ()
    cell: str = "rmse"
    paper_row: Optional[Tuple[float, ...]] = None


def _merge(*parts: Fields) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    gains: Dict[str, Any] = {}
    for p in parts:
        for k, v in p.items():
            if k == "gains":
                gains.update(v)
            else:
                out[k] = v
    if gains:
        out["gains"] = gains
    return out


def _cumulative(steps: Sequence[Tuple[str, Fields]]) -> List[Tuple[str, Fields]]:
    rows, acc = [], {}
    for label, gains in steps:
        acc = dict(acc, **gains)
        rows.append((label, {"gains": dict(acc)}))
    return rows


_BETAS_A = (-0.9, 0.0, 0.5, 0.9)
_STABLE = {"variant": "stable"}
#: The literal law and the deviations that make the ``stable`` variant, added one at a time.
_ATTEMPTS = _cumulative([
    ("V0 paper (literal)", {"variant": "paper"}),
    ("V1 +projection of estimates [0.5, 2]", {"estimate_bounds": "0.5,2.0"}),
    ("V2 +nominal m, I in coordinates", {"nominal_coords": True}),
    ("V3 +gravity-free z compensator", {"gravity_free_compensator": True}),
    ("V4 +rho term off", {"rho_term": False}),
    ("V5 +fractional term in position loop only", {"fractional_attitude": False}),
    ("V6 +y1 leak 20/s", {"y1_leak": 20.0}),
    ("V7 +tilt limit 1.0 rad", {"tilt_limit": 1.0}),
]) + [
    ("stable (the variant)", {"gains": _STABLE}),
    ("V8 stable, compensator off", {"gains": dict(_STABLE, compensator=False)}),
    ("V9 stable, tilt limit 0.5236 rad", {"gains": dict(_STABLE, tilt_limit=0.5236)}),
    ("V10 stable, y1 leak 5/s", {"gains": dict(_STABLE, y1_leak=5.0)}),
    ("V11 stable, y1 leak 80/s", {"gains": dict(_STABLE, y1_leak=80.0)}),
    ("V12 stable, Riemann-Liouville start", {"gains": dict(_STABLE, fo_start="rl")}),
    ("V13 stable, fractional term in attitude too", {"gains": dict(_STABLE, fractional_attitude=True)}),
    ("V14 stable, no projection", {"gains": dict(_STABLE, estimate_bounds="none")}),
]

_LIGHT = {"plant": {k: 0.7 * getattr(NOMINAL, k) for k in ("m", "Ix", "Iy", "Iz")}}
_CELLS_D = ({"payload": 2.0, "tau": 0.05}, {"payload": 2.0, "tau": 0.1},
            {"payload": 4.0, "tau": 0.05}, {"payload": 4.0, "tau": 0.1})


def _cell(payload: float, tau: float, **more: Any) -> Tuple[str, Fields]:
    return f"{payload:g}, {tau:g}", dict(payload=payload, tau=tau, **more)


_GUSTS = {"disturbances": ({"kind": "gust", "channel": 1, "rms": 1.0, "seed": 1},
                           {"kind": "gust", "channel": 2, "rms": 1.0, "seed": 2},
                           {"kind": "step", "channel": 3, "value": 2.0, "t0": 15.0}),
          "window": (5.0, 30.0)}


def _forms() -> List[Tuple[str, Fields]]:
    rows: List[Tuple[str, Fields]] = [("off (frac_gain 0)", {})]
    for h in (0.1, 0.3, 1.0):
        for start, name in (("caputo", "Caputo"), ("rl", "RL")):
            rows.append((f"frac_gain {h:g}, {name}, r 0.1", {"gains": {"frac_gain": h, "fo_start": start}}))
    return rows


#: The tables ``fo-quad variants`` makes, by name.
TABLES: Dict[str, Table] = {
    "attempts": Table(
        "From the literal law to the stable variant: grid A, d3 = 0, tau = 0; RMSE [m] (u1 RMS [N])",
        {"controller": "rbf_adfobc", "payload": 0.0, "tau": 0.0},
        _ATTEMPTS, [(f"β = {b:g}", {"beta": b}) for b in _BETAS_A], cell="rmse_u1",
        paper_row=tuple(TABLE3_RMSE[0.0][b] for b in _BETAS_A)),
    "rl": Table(
        "The stable variant with a Riemann-Liouville start (fo_start: rl): Table 3's cells, RMSE [m]",
        {"controller": "rbf_adfobc", "tau": 0.0, "gains": dict(_STABLE, fo_start="rl")},
        [(f"payload {p:g}", {"payload": p}) for p in (0.0, 2.0, 4.0, 6.0)],
        [(f"β = {b:g}", {"beta": b}) for b in (-0.9, -0.5, -0.1, 0.0, 0.1, 0.5, 0.9)]),
    "ablation": Table(
        "Our variant with one part changed (β = 0.5): RMSE [m] at (payload, τ); the last two "
        "columns fly a vehicle of 0.7 × the nominal mass and inertia",
        {"controller": "rbf_adfobc", "beta": 0.5},
        [("our variant (defaults)", {}),
         ("no prediction (τ̂ = 1 µs, fixed)", {"gains": {"tau_hat": 1e-6, "tau_estimation": False}}),
         ("no delay estimate (τ̂ = 0.05 fixed)", {"gains": {"tau_estimation": False}}),
         ("no learning (networks off)", {"gains": {"learn_pos": 0.0, "learn_att": 0.0}}),
         ("no command filters (4000 rad/s)", {"gains": {"filter_pos": 4000.0, "filter_att": 4000.0,
                                                        "filter_rate": 4000.0}}),
         ("Eq. 15 by the measured attitude", {"gains": {"exact_inversion": False}}),
         ("no yaw correction", {"gains": {"yaw_correction": False}}),
         ("fast yaw setpoint (60 rad/s)", {"gains": {"filter_yaw": 60.0}}),
         ("tilt limit 1.0 rad", {"gains": {"tilt_limit": 1.0}}),
         ("fractional term: Caputo, h = 0.3, β = 0.5", {"gains": {"frac_gain": 0.3, "fo_start": "caputo"}}),
         ("fractional term: RL, h = 0.3, β = -0.5", {"beta": -0.5, "gains": {"frac_gain": 0.3, "fo_start": "rl"}}),
         ("mass adaptation on (γ = 2)", {"gains": {"gamma_mass": 2.0}})],
        [_cell(2, 0.05), _cell(2, 0.1), _cell(4, 0.05), _cell(4, 0.1), _cell(0, 0.1), _cell(0, 0),
         _cell(6, 0), ("−30 %: 2, 0.1", dict(_LIGHT, payload=2.0, tau=0.1)),
         ("−30 %: 4, 0.1", dict(_LIGHT, payload=4.0, tau=0.1))]),
    "fractional": Table(
        "The fractional term of our variant: mean RMSE [m] over grid D's four cells, and its change "
        "against the term off",
        {"controller": "rbf_adfobc"}, _forms(),
        [(f"β = {b:g}", {"beta": b}) for b in (-0.9, -0.5, 0.5, 0.9)], over=_CELLS_D, cell="relative"),
    "gusts": Table(
        "The fractional term against changing disturbances (gusts of 1 m/s² RMS on d1 and d2, d3 "
        "stepping up by 2 at 15 s; RMSE over 5–30 s): mean RMSE [m] over (2, 0.05) and (4, 0.10)",
        dict(_GUSTS, controller="rbf_adfobc"), _forms(),
        [(f"{nets}, β = {b:g}", dict({"beta": b}, **({} if nets == "networks on" else
                                                     {"gains": {"learn_pos": 0.0}})))
         for nets in ("networks on", "position networks off") for b in (-0.5, 0.5)],
        over=({"payload": 2.0, "tau": 0.05}, {"payload": 4.0, "tau": 0.1}), cell="relative"),
    "mismatch": Table(
        "Grid D on a vehicle of other mass and inertia (m, Ix, Iy, Iz all scaled; the laws keep the "
        "nominal model): RMSE [m]",
        {"beta": 0.5},
        [("ours", {"controller": "rbf_adfobc"}), ("LQR (from yaw 0)", {"controller": "lqr"}),
         ("FOPID (from yaw π)", {"controller": "fopid", "initial_yaw": math.pi})],
        [(f"{100 * (f - 1):+.0f} %: {c['payload']:g}, {c['tau']:g}",
          dict(c, plant={k: f * getattr(NOMINAL, k) for k in ("m", "Ix", "Iy", "Iz")}))
         for f in (0.7, 1.3) for c in _CELLS_D]),
    "torque_delay": Table(
        "The delay on every input u1..u4 (not the paper's setting), payload 2: RMSE [m]",
        {"payload": 2.0, "delay_channels": (1, 2, 3, 4)},
        [("ours, no torque prediction", {"controller": "rbf_adfobc"}),
         ("ours, tau_hat_torque 0.02 s", {"controller": "rbf_adfobc", "gains": {"tau_hat_torque": 0.02}}),
         ("ours, tau_hat_torque 0.04 s", {"controller": "rbf_adfobc", "gains": {"tau_hat_torque": 0.04}}),
         ("LQR", {"controller": "lqr"})],
        [(f"τ = {t:g}", {"tau": t}) for t in (0.02, 0.04)]),
}


def table_scenarios(table: Table, duration: Optional[float] = None) -> List[List[List[Scenario]]]:
    """The scenarios of every cell, ``[row][column][run]``.

    Parameters
    ----------
    table : Table
        The table.
    duration : float, optional
        Simulated time of every run [s] (default the scenario's 30 s); a window beyond it is
        cut to it.

    Returns
    -------
    list
        ``[row][column]`` lists of scenarios (one, or one per ``over`` entry).
    """
    out = []
    for _rl, row in table.rows:
        cols = []
        for _cl, col in table.columns:
            runs = []
            for extra in (table.over or ({},)):
                fields = _merge(table.base, row, col, extra)
                if duration is not None:
                    fields["duration"] = duration
                    t0, t1 = fields.get("window", (0.0, 30.0))
                    fields["window"] = (min(t0, duration / 2), min(t1, duration))
                runs.append(scenario_from_mapping(fields))
            cols.append(runs)
        out.append(cols)
    return out


def run_table(table: Table, *, duration: Optional[float] = None, jobs: int = 2,
              progress: Optional[Callable[[int, int, str], None]] = None) -> Dict[str, Any]:
    """Fly every run of ``table`` and gather its cells.

    Parameters
    ----------
    table : Table
        The table.
    duration : float, optional
        Simulated time of every run [s] (default 30 s).
    jobs : int
        Worker processes (1: this process).
    progress : callable, optional
        ``progress(done, total, label)`` as in :func:`~fo_quad_sim.study.sweep.run_scenarios`.

    Returns
    -------
    dict
        ``title``, ``columns``, ``paper`` (or None) and ``rows``: each ``{"label", "cells"}``,
        a cell ``{"rmse", "u1_rms", "diverged_at"}`` (one run) or ``{"rmse", "change"}`` (a
        mean; ``rmse`` None when a run of it was unstable).
    """
    from fo_quad_sim.study.sweep import run_scenarios

    grid = table_scenarios(table, duration)
    flat = [sc for row in grid for col in row for sc in col]
    sums = run_scenarios(flat, jobs=jobs, progress=progress)
    it = iter(sums)
    rows = []
    for (label, _), row in zip(table.rows, grid):
        cells = []
        for col in row:
            got = [next(it) for _ in col]
            if table.cell == "rmse_u1" or (table.cell == "rmse" and len(got) == 1):
                s = got[0]
                t = None if s["stable"] else s["simulated"]
                cells.append({"rmse": s["rmse"] if s["stable"] else None,
                              "u1_rms": s["u_rms"][0] if s["stable"] else None, "diverged_at": t})
            else:
                ok = all(s["stable"] and s["rmse"] is not None for s in got)
                cells.append({"rmse": sum(s["rmse"] for s in got) / len(got) if ok else None,
                              "unstable": sum(1 for s in got if not s["stable"])})
        rows.append({"label": label, "cells": cells})
    if table.cell == "relative":
        first = rows[0]["cells"]
        for r in rows[1:]:
            for c, f in zip(r["cells"], first):
                c["change"] = (None if c["rmse"] is None or f["rmse"] is None
                               else 100.0 * (c["rmse"] / f["rmse"] - 1.0))
    return {"title": table.title, "columns": [c for c, _ in table.columns],
            "paper": list(table.paper_row) if table.paper_row else None, "rows": rows}


def _fmt_cell(c: Mapping[str, Any], kind: str) -> str:
    if kind == "rmse_u1":
        if c["rmse"] is None:
            return f"diverged at {c['diverged_at']:g} s"
        return f"{c['rmse']:.3f} (u1 {c['u1_rms']:.1f})"
    if c["rmse"] is None:
        return f"unstable ({c['unstable']} run{'s' if c.get('unstable', 0) != 1 else ''})" \
            if "unstable" in c else f"diverged at {c['diverged_at']:g} s"
    if "change" in c and c["change"] is not None:
        return f"{c['rmse']:.4f} ({c['change']:+.1f} %)"
    return f"{c['rmse']:.4f}"


def markdown(result: Mapping[str, Any], kind: str) -> str:
    """The table of :func:`run_table`'s ``result`` as a Markdown table."""
    cols = result["columns"]
    lines = [f"**{result['title']}**", "", "| | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    if result.get("paper"):
        lines.append("| paper, Table 3 | " + " | ".join(f"{v:.4f}" for v in result["paper"]) + " |")
    for r in result["rows"]:
        lines.append(f"| {r['label']} | " + " | ".join(_fmt_cell(c, kind) for c in r["cells"]) + " |")
    return "\n".join(lines)
