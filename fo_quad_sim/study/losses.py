"""What saves a Monte Carlo study's lost runs (``fo-quad montecarlo --explain-losses``).

Each unstable run is flown again once per entry of :data:`FIXES`: the same sample with one of
its factors put back (the nominal inertia, no gusts, the delay capped, ...) and everything else
as drawn, the gusts and jitter from the same seeds.  A fix *saves* a run when the run then flies
its whole duration.  The counts per law say what a law loses its vehicles to.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

__all__ = ["FIXES", "explain_losses", "losses_lines"]

Factors = Dict[str, float]


def _set(**values: float) -> Callable[[Factors], Factors]:
    return lambda f: dict(f, **values)


#: The changes a lost run is flown again with, one at a time: ``(name, factors -> factors)``.
FIXES: Tuple[Tuple[str, Callable[[Factors], Factors]], ...] = (
    ("nominal plant", _set(m_scale=1.0, Ix_scale=1.0, Iy_scale=1.0, Iz_scale=1.0)),
    ("nominal inertia", _set(Ix_scale=1.0, Iy_scale=1.0, Iz_scale=1.0)),
    ("nominal Ix and Iy", _set(Ix_scale=1.0, Iy_scale=1.0)),
    ("nominal Iz", _set(Iz_scale=1.0)),
    ("nominal mass", _set(m_scale=1.0)),
    ("no jitter", _set(jitter=0.0)),
    ("no gusts", _set(gust_x=0.0, gust_y=0.0, gust_z=0.0)),
    ("delay capped at 0.10 s", lambda f: dict(f, tau=min(f["tau"], 0.10))),
)


def explain_losses(cfg, rows: Sequence[Mapping[str, Any]], *, jobs: int = 2, executor: str = "local",
                   scheduler=None, progress: Optional[Callable[[int, int, str], None]] = None
                   ) -> Dict[str, Dict[str, Any]]:
    """Fly every lost run of a study again with each of :data:`FIXES`.

    Parameters
    ----------
    cfg : MonteCarloConfig
        The study.
    rows : sequence of dict
        Its runs, as :func:`~fo_quad_sim.study.montecarlo.run_montecarlo` returns them (each
        with its ``law``, ``sample``, factors and ``stable``).
    jobs, executor, scheduler
        Where the runs fly, as in :func:`~fo_quad_sim.study.sweep.run_scenarios`.
    progress : callable, optional
        ``progress(done, total, label)`` as in :func:`~fo_quad_sim.study.sweep.run_scenarios`.

    Returns
    -------
    dict
        Per law with a lost run: ``lost`` (how many), ``saved_by`` (per fix, how many of them
        it saves) and ``runs`` (per lost run, the fixes that save it).
    """
    from fo_quad_sim.study.montecarlo import scenario_of
    from fo_quad_sim.study.montecarlo_config import FACTORS
    from fo_quad_sim.study.sweep import run_scenarios

    lost = [r for r in rows if not r["stable"]]
    scs = [scenario_of(cfg, r["law"], r["sample"], fix({k: r[k] for k in FACTORS}))
           for r in lost for _name, fix in FIXES]
    sums = run_scenarios(scs, jobs=jobs, executor=executor, scheduler=scheduler,
                                 progress=progress) if scs else []
    out: Dict[str, Dict[str, Any]] = {}
    for j, r in enumerate(lost):
        got = sums[j * len(FIXES):(j + 1) * len(FIXES)]
        law = out.setdefault(r["law"], {"lost": 0, "saved_by": {n: 0 for n, _ in FIXES}, "runs": {}})
        law["lost"] += 1
        saves = [name for (name, _), s in zip(FIXES, got) if s["stable"]]
        for name in saves:
            law["saved_by"][name] += 1
        law["runs"][r["run"]] = saves
    return out


def losses_lines(losses: Mapping[str, Mapping[str, Any]]) -> List[str]:
    """The report's section on :func:`explain_losses`'s result (Markdown lines)."""
    if not losses:
        return ["## What saves the lost runs", "", "No run was lost."]
    names = [n for n, _ in FIXES]
    lines = ["## What saves the lost runs", "",
             "Each lost run flown again with one change and the rest of its sample as drawn; a cell "
             "counts the lost runs that change makes fly their whole duration.", "",
             "| law | lost | " + " | ".join(names) + " |", "|---" * (len(names) + 2) + "|"]
    for law, v in losses.items():
        lines.append(f"| {law} | {v['lost']} | " + " | ".join(str(v["saved_by"][n]) for n in names) + " |")
    return lines
