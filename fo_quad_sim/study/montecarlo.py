"""Monte Carlo robustness: the laws flown on the same seeded samples of an uncertain vehicle.

Each sample draws, from the distributions of a
:class:`~fo_quad_sim.study.montecarlo_config.MonteCarloConfig` (seeded, so a study is
reproducible from its seed):

* plant mismatch: mass and each moment of inertia scaled by a factor uniform in
  ``1 +- mass`` / ``1 +- inertia`` (the controllers keep Table 1's nominal values);
* payload ``d3`` uniform in ``payload``, delay ``tau`` uniform in ``tau`` (rounded to the
  plant step), on the thrust channel as in the paper's runs;
* a seeded gust on each of d1, d2, d3 with an RMS uniform in ``[0, gust]``;
* a jitter on that delay uniform in ``jitter`` (each command then travels ``tau`` plus up to
  that, in whole plant steps: :func:`fo_quad_sim.model.delay.transport_lags`), and measurement
  noise of standard deviation ``noise_scale * noise[channel]`` with ``noise_scale`` uniform in
  ``[0, 1]`` (none while ``noise`` is empty); both seeded per sample.

Sample ``i``'s first nine factors come from ``default_rng(seed)``, its jitter and noise scale
from ``default_rng([seed, 1])``, row by row: a sample keeps its values in a larger study and
when the jitter or noise options change.

Every law runs on every sample (same vehicle, same gusts).  Besides the registered laws
(:data:`~fo_quad_sim.study.montecarlo_config.MC_LAWS`), a study may fly ``variants``: a label
of its own for a registered law with other gains (``{law: lqr, gains: {r: 12.5}}``), or for
the law and gains of a file that ``fo-quad sim --config`` reads (``{file: lqr_tuned.yaml}``,
the file ``fo-quad tune`` writes), so tuned gains meet the same samples as the defaults.  The
runs are stepped together by the batched runner, in chunks that go to the local process pool or to Dask
(:func:`fo_quad_sim.study.sweep.run_scenarios`); the report:
:mod:`~fo_quad_sim.study.montecarlo_report`.  The result holds, per law, the success rate
and quantiles of RMSE and control RMS, and each run's factors; :func:`worst_cases` picks the
runs to replay (unstable first, then the largest RMSE), each a complete scenario.
"""

from __future__ import annotations

from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from fo_quad_control.params import NOMINAL
from fo_quad_msgs.params import MAX_SEED
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.study.montecarlo_config import (_FIRST, FACTORS, MC_LAWS, QUANTILES, MonteCarloConfig, law_setup,
                                                 mc_laws)

__all__ = ["MonteCarloConfig", "sample_factors", "scenario_of", "scenarios", "summarize", "worst_cases",
           "run_montecarlo", "law_setup", "journal", "FACTORS", "QUANTILES", "MC_LAWS", "mc_laws", "CSV_COLUMNS"]


def sample_factors(cfg: MonteCarloConfig) -> List[Dict[str, float]]:
    """The samples' factors, drawn from one generator seeded with ``cfg.seed`` (so sample ``i``
    depends on the seed and ``i`` only, never on the laws).
    """
    # One row of uniforms per sample, drawn in order: sample i is the same in a larger study.
    u = np.concatenate([np.random.default_rng(cfg.seed).random((cfg.samples, len(_FIRST))),
                        np.random.default_rng([cfg.seed, 1]).random((cfg.samples, len(FACTORS) - len(_FIRST)))],
                       axis=1)
    lo = {"m_scale": 1.0 - cfg.mass, "Ix_scale": 1.0 - cfg.inertia, "Iy_scale": 1.0 - cfg.inertia,
          "Iz_scale": 1.0 - cfg.inertia, "payload": cfg.payload[0], "tau": cfg.tau[0], "gust_x": 0.0,
          "gust_y": 0.0, "gust_z": 0.0, "jitter": cfg.jitter[0], "noise_scale": 0.0}
    hi = {"m_scale": 1.0 + cfg.mass, "Ix_scale": 1.0 + cfg.inertia, "Iy_scale": 1.0 + cfg.inertia,
          "Iz_scale": 1.0 + cfg.inertia, "payload": cfg.payload[1], "tau": cfg.tau[1], "gust_x": cfg.gust,
          "gust_y": cfg.gust, "gust_z": cfg.gust, "jitter": cfg.jitter[1], "noise_scale": 1.0 if cfg.noise else 0.0}
    out = []
    for row in u:
        f = {k: float(lo[k] + (hi[k] - lo[k]) * v) for k, v in zip(FACTORS, row)}
        for k in ("tau", "jitter"):
            f[k] = round(round(f[k] / cfg.dt) * cfg.dt, 12)   # a whole number of plant steps
        out.append(f)
    return out


def run_seed(seed: int, k: int) -> int:
    """The ``k``-th seed drawn from a study's ``seed``: ``seed * 1000003 + k``, wrapped into
    ``0..MAX_SEED`` so that every run, a worst case's file included, can be flown by the graph.
    """
    return (seed * 1_000_003 + k) % (MAX_SEED + 1)


def scenario_of(cfg: MonteCarloConfig, law: str, i: int, f: Mapping[str, float]) -> Scenario:
    """The scenario of law ``law`` on sample ``i`` with factors ``f``."""
    controller, gains, yaw = law_setup(cfg, law)
    plant = {"m": NOMINAL.m * f["m_scale"], "Ix": NOMINAL.Ix * f["Ix_scale"], "Iy": NOMINAL.Iy * f["Iy_scale"],
             "Iz": NOMINAL.Iz * f["Iz_scale"]}
    gusts = tuple({"kind": "gust", "channel": ch, "rms": f[key], "seed": run_seed(cfg.seed, 3 * i + ch)}
                  for ch, key in ((1, "gust_x"), (2, "gust_y"), (3, "gust_z")) if f[key] > 0.0)
    extra = dict(cfg.extra)
    noise = {ch: f["noise_scale"] * sigma for ch, sigma in cfg.noise.items()} if f["noise_scale"] > 0 else {}
    return Scenario(controller=controller, gains=dict(gains, **extra.pop("gains", {})), payload=f["payload"],
                    tau=round(f["tau"], 12), jitter=f["jitter"], noise=noise, plant=plant, disturbances=gusts,
                    duration=cfg.duration, dt=cfg.dt,
                    control_dt=cfg.dt, window=extra.pop("window", (0.0, min(30.0, cfg.duration))),
                    initial_yaw=extra.pop("initial_yaw", yaw),
                    seed=extra.pop("seed", run_seed(cfg.seed, i)), **extra)


def scenarios(cfg: MonteCarloConfig) -> List[Tuple[str, int, Scenario]]:
    """Every run of the study, law-major.

    Parameters
    ----------
    cfg : MonteCarloConfig
        The study.

    Returns
    -------
    list of tuple
        ``(law, sample index, scenario)`` for each law and each of ``cfg.samples`` draws.
    """
    fs = sample_factors(cfg)
    return [(law, i, scenario_of(cfg, law, i, f)) for law in cfg.laws for i, f in enumerate(fs)]


def _quantiles(v: Sequence[float]) -> Optional[Dict[str, float]]:
    if not len(v):
        return None
    a = np.asarray(v, dtype=float)
    out = {f"q{int(round(q * 100)):02d}": float(np.quantile(a, q)) for q in QUANTILES}
    out.update(mean=float(a.mean()), max=float(a.max()))
    return out


def summarize(cfg: MonteCarloConfig, results: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """Per law: runs, stable count and rate, quantiles of RMSE and of each control RMS (stable runs).

    Parameters
    ----------
    cfg : MonteCarloConfig
        The study.
    results : sequence of dict
        One row per run, as :func:`run_montecarlo` gives them.

    Returns
    -------
    dict
        ``{law: {"runs", "stable", "success_rate", "rmse", "u_rms"}}``, the quantiles over the
        stable runs.
    """
    laws: Dict[str, Any] = {}
    for law in cfg.laws:
        rows = [r for r in results if r["law"] == law]
        ok = [r for r in rows if r["stable"]]
        laws[law] = {"runs": len(rows), "stable": len(ok), "success_rate": len(ok) / len(rows) if rows else None,
                     "rmse": _quantiles([r["rmse"] for r in ok]),
                     "u_rms": [_quantiles([r["u_rms"][j] for r in ok]) for j in range(4)]}
    return {"config": cfg.to_dict(), "laws": laws}


def worst_cases(cfg: MonteCarloConfig, results: Sequence[Dict[str, Any]]) -> Dict[str, List[Dict[str, Any]]]:
    """Per law, the ``cfg.worst`` worst runs: the unstable ones first (earliest failure first), then
    the largest RMSE; each row as in ``results``.
    """
    out = {}
    for law in cfg.laws:
        rows = [r for r in results if r["law"] == law]
        rows.sort(key=lambda r: (0, r["fail_step"] if r["fail_step"] is not None else 0) if not r["stable"]
                  else (1, -r["rmse"]))
        out[law] = rows[:cfg.worst]
    return out


#: The columns of ``runs.csv``: one row a run, in the order the runs finish while the study
#: runs (so an interrupted study keeps them), law-major once it is done.
CSV_COLUMNS = ("run", "law", "sample", *FACTORS, "stable", "rmse", "u1_rms", "u2_rms", "u3_rms", "u4_rms",
               "fail_step", "cause")


def _opt(kind):
    return lambda text: None if text == "" else kind(text)


def _stable(text: str) -> bool:
    if text not in ("True", "False"):
        raise ValueError(text)
    return text == "True"


_PARSE = {"sample": int, **{f: float for f in FACTORS}, "stable": _stable, "rmse": _opt(float),
          **{f"u{j}_rms": _opt(float) for j in range(1, 5)}, "fail_step": _opt(int), "cause": _opt(str)}


def _flat(row: Mapping[str, Any]) -> Dict[str, Any]:
    out = {k: v for k, v in row.items() if k != "u_rms"}
    out.update({f"u{j + 1}_rms": v for j, v in enumerate(row["u_rms"])})
    return out


def _nested(flat: Mapping[str, Any]) -> Dict[str, Any]:
    out = {k: v for k, v in flat.items() if not (k.startswith("u") and k.endswith("_rms"))}
    out["u_rms"] = [flat[f"u{j}_rms"] for j in range(1, 5)]
    return out


def journal(cfg: MonteCarloConfig, out_dir: str):
    """The study's run journal in ``out_dir`` (see :mod:`fo_quad_sim.study.outdir`), opened: the
    runs a folder holds of this very study are kept, a folder of another study is refused.
    """
    from fo_quad_sim.study.outdir import RunJournal

    return RunJournal(out_dir, {"montecarlo": cfg.to_dict()}, CSV_COLUMNS, _PARSE,
                      what="Monte Carlo study").open()


def study_batch(n: int, jobs: int) -> int:
    """The runs in a batch of a study of ``n`` runs on ``jobs`` workers: four batches a worker, so an
    interrupted study has kept most of what it flew, and no fewer than 16 runs, the size from
    which a batch steps its runs at close to its full speed.
    """
    from fo_quad_sim.study.sweep import MAX_BATCH_RUNS

    return int(min(MAX_BATCH_RUNS, max(16, -(-n // (4 * max(1, jobs))))))


def run_montecarlo(cfg: MonteCarloConfig, *, jobs: int = 2, executor: str = "local", scheduler=None,
                   progress=None, journal=None) -> Tuple[Dict[str, Any], List[Dict[str, Any]], Dict[str, Scenario]]:
    """Fly the study.

    Parameters
    ----------
    cfg : MonteCarloConfig
        What is sampled and flown.
    jobs : int
        Workers of the local pool.
    executor : str
        ``local`` or ``dask``.
    scheduler : str or dask Client, optional
        The Dask scheduler (``executor="dask"``).
    progress : callable, optional
        ``progress(done, total, label)``: simulated steps so far.
    journal : RunJournal, optional
        (:func:`journal`) Each run is written to it as its batch ends, and the runs it
        already holds are not flown again.

    Returns
    -------
    tuple
        ``(summary, rows, scenarios by run name)``: :func:`summarize`'s summary, one row per
        run with its law, sample, factors and metrics (``stable``, ``rmse``, ``u_rms``,
        ``fail_step``, ``cause``), and each run's scenario.
    """
    from fo_quad_sim.study.sweep import run_scenarios

    runs = scenarios(cfg)
    fs = sample_factors(cfg)
    names = [f"{law}/{i}" for law, i, _ in runs]

    def row(k: int, s: Mapping[str, Any]) -> Dict[str, Any]:
        law, i, _ = runs[k]
        return {"run": names[k], "law": law, "sample": i, **fs[i], "stable": s["stable"], "rmse": s["rmse"],
                "u_rms": s["u_rms"], "fail_step": s["fail_step"], "cause": s["cause"]}

    kept = {} if journal is None else {n: _nested(r) for n, r in journal.rows.items()}
    fresh: Dict[int, Dict[str, Any]] = {}

    def on_done(idx, res):
        got = [row(k, s) for k, s in zip(idx, res)]
        fresh.update(zip(idx, got))
        if journal is not None:
            journal.append([_flat(r) for r in got])

    if len(kept) < len(names):
        run_scenarios([sc for _, _, sc in runs], jobs=jobs, executor=executor, scheduler=scheduler,
                      progress=progress, on_done=on_done, batch=study_batch(len(runs), jobs),
                      skip=[k for k, n in enumerate(names) if n in kept])
    rows = [fresh[k] if k in fresh else dict(kept[n], **{f: fs[runs[k][1]][f] for f in FACTORS})
            for k, n in enumerate(names)]
    return summarize(cfg, rows), rows, {n: sc for n, (_, _, sc) in zip(names, runs)}
