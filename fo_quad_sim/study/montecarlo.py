"""Monte Carlo robustness: the laws flown on the same seeded samples of an uncertain vehicle.

Each sample draws, from the distributions of a :class:`MonteCarloConfig` (seeded, so a
study is reproducible from its seed):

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
(:data:`MC_LAWS`), a study may fly ``variants``: a label of its own for a registered law with
other gains (``{law: lqr, gains: {r: 12.5}}``), or for the law and gains of a file that
``fo-quad sim --config`` reads (``{file: lqr_tuned.yaml}``, the file ``fo-quad tune`` writes),
so tuned gains meet the same samples as the defaults.  The runs are stepped together by
the batched runner, in chunks that go to the local process pool or to Dask
(:func:`fo_quad_sim.study.sweep.run_scenarios`).  The result holds, per law, the success rate
and quantiles of RMSE and control RMS, and each run's factors; :func:`worst_cases` picks the
runs to replay (unstable first, then the largest RMSE), each a complete scenario.
"""

from __future__ import annotations

import math
import os
import shlex
import re
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from fo_quad_control.params import NOMINAL
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import MAX_SEED, check_seed
from fo_quad_sim.model.scenario import Scenario, load_scenario
from fo_quad_sim.study.sweep import LAWS, START_YAW

__all__ = ["MonteCarloConfig", "sample_factors", "scenario_of", "scenarios", "summarize", "worst_cases",
           "run_montecarlo", "write_report", "law_setup", "FACTORS", "QUANTILES", "MC_LAWS", "mc_laws"]

#: The laws a study may fly: the sweeps' labels and the literal law of the paper's Section 4
#: (``variant: paper``), which the paper sweeps leave out because it diverges at once.
MC_LAWS = dict(LAWS, rbf_adfobc_paper=("rbf_adfobc", {"variant": "paper"}))


def mc_laws() -> Dict[str, Tuple[str, Dict[str, Any]]]:
    """:data:`MC_LAWS` and every other registered law (a plugin's) under its own name, default gains."""
    from fo_quad_control.contract import available

    return {**{n: (n, {}) for n in available()}, **MC_LAWS}

#: The sampled factors, in the order of the scatter plots.
FACTORS = ("m_scale", "Ix_scale", "Iy_scale", "Iz_scale", "payload", "tau", "gust_x", "gust_y", "gust_z",
           "jitter", "noise_scale")
#: The factors drawn by the first generator (the others by the second, see the module docstring).
_FIRST = FACTORS[:9]
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
#: Scenario fields each run gets from the study (drawn, or its own keys), never from ``extra``.
DRAWN = ("controller", "payload", "tau", "jitter", "noise", "plant", "disturbances", "duration", "dt",
         "control_dt")


def _range(name: str, v: Any) -> Tuple[float, float]:
    try:
        lo, hi = (float(v[0]), float(v[1]))
    except (TypeError, ValueError, IndexError):
        raise ConfigError(f"montecarlo {name} must be a range [low, high], got {v!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
        raise ConfigError(f"montecarlo {name} must be a range 0 <= low <= high, got {v!r}")
    return lo, hi


@dataclass(frozen=True)
class MonteCarloConfig:
    """What a Monte Carlo study samples and flies (see the module docstring)."""

    samples: int = 200
    seed: int = 0
    laws: Tuple[str, ...] = ("lqr", "fopid", "rbf_adfobc")
    mass: float = 0.30              # mass factor uniform in 1 +- mass
    inertia: float = 0.30           # each of Ix, Iy, Iz: factor uniform in 1 +- inertia
    payload: Tuple[float, float] = (0.0, 6.0)    # d3 [m/s^2]
    tau: Tuple[float, float] = (0.0, 0.15)       # delay on the thrust [s]
    gust: float = 0.5               # RMS of each of the d1..d3 gusts, uniform in [0, gust] [m/s^2]
    jitter: Tuple[float, float] = (0.0, 0.02)    # extra delay per command, up to a value uniform in this [s]
    noise: Dict[str, float] = field(default_factory=dict)   # largest sigma per state channel (scaled per sample)
    duration: float = 30.0
    dt: float = 1e-3
    worst: int = 3                  # worst cases kept per law
    extra: Dict[str, Any] = field(default_factory=dict)   # any other Scenario fields, for every run
    variants: Dict[str, Any] = field(default_factory=dict)   # label -> {law, gains} or {file}; flown too

    def __post_init__(self) -> None:
        object.__setattr__(self, "variants", _variants(self.variants))
        # a variant is flown whether or not ``laws`` names it (after the laws listed)
        object.__setattr__(self, "laws", tuple(self.laws) + tuple(v for v in self.variants if v not in self.laws))
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or not 1 <= self.samples <= 1_000_000:
            raise ConfigError(f"montecarlo samples must be a whole number in 1..1000000, got {self.samples!r}")
        check_seed("montecarlo seed", self.seed)
        laws = tuple(self.laws)
        bad = [law for law in laws if law not in mc_laws() and law not in self.variants]
        if not laws or bad or len(set(laws)) != len(laws):
            raise ConfigError(f"montecarlo laws must be distinct names among {sorted(mc_laws())}"
                              + (f" or the variants {sorted(self.variants)}" if self.variants else "")
                              + f", got {list(laws)!r}")
        object.__setattr__(self, "laws", laws)
        for name in ("mass", "inertia"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0.0 <= v < 1.0:
                raise ConfigError(f"montecarlo {name} must be a fraction in [0, 1), got {v!r}")
        object.__setattr__(self, "payload", _range("payload", self.payload))
        object.__setattr__(self, "tau", _range("tau", self.tau))
        object.__setattr__(self, "jitter", _range("jitter", self.jitter))
        if not isinstance(self.noise, Mapping):
            raise ConfigError(f"montecarlo noise must map state channels to standard deviations, got {self.noise!r}")
        Scenario(noise=dict(self.noise))   # the channels and values must make a valid scenario
        if isinstance(self.gust, bool) or not isinstance(self.gust, (int, float)) or not 0.0 <= self.gust < 1e3:
            raise ConfigError(f"montecarlo gust must be an RMS in [0, 1000) m/s^2, got {self.gust!r}")
        if isinstance(self.worst, bool) or not isinstance(self.worst, int) or self.worst < 0:
            raise ConfigError(f"montecarlo worst must be a whole number >= 0, got {self.worst!r}")
        if not isinstance(self.extra, Mapping):
            raise ConfigError(f"montecarlo extra must map scenario fields to values, got {self.extra!r}")
        names = {f.name for f in fields(Scenario)}
        unknown = sorted(str(k) for k in self.extra if k not in names)
        if unknown:
            raise ConfigError(f"montecarlo extra has unknown key(s) {unknown}: it takes scenario fields, "
                              f"except those the study sets ({', '.join(DRAWN)})")
        drawn = sorted(k for k in self.extra if k in DRAWN)
        if drawn:
            raise ConfigError(f"montecarlo extra sets {drawn}, which the study draws or sets for every run; "
                              "use the study's own keys (payload, tau, jitter, noise, mass, inertia, gust, "
                              "duration, dt, laws)")
        for law in laws:   # the fixed fields must make a valid scenario with every law flown
            controller, gains, _yaw = law_setup(self, law)
            extra = dict(self.extra)
            try:
                Scenario(controller=controller, gains=dict(gains, **extra.pop("gains", {})), duration=self.duration,
                         dt=self.dt, control_dt=self.dt, window=(0.0, min(30.0, self.duration)), **extra)
            except ConfigError as exc:
                raise ConfigError(f"montecarlo extra with law {law} ({controller}): {exc}") from None

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], base_dir: Optional[str] = None,
                     more_variants: Optional[Mapping[str, Any]] = None, **overrides: Any) -> "MonteCarloConfig":
        """From a YAML mapping (``montecarlo:`` or top level), then ``overrides`` (CLI flags).
        A variant's relative ``file`` is taken relative to ``base_dir`` (the config file's folder);
        ``more_variants`` (``--tuned``) are added to the file's, a label given twice refused.
        """
        if "montecarlo" in data and len(data) == 1:
            data = data["montecarlo"]
        if not isinstance(data, Mapping) or ("montecarlo" in data and not data.get("montecarlo")):
            raise ConfigError(f"the montecarlo: section is empty or not a mapping (got {data!r}); leave it out "
                              "for the defaults, or give it keys")
        if more_variants:
            mine = dict(data.get("variants") or {})
            twice = sorted(set(mine) & set(more_variants))
            if twice:
                raise ConfigError(f"montecarlo variant label(s) {twice} given twice")
            data = dict(data, variants=dict(mine, **more_variants))
        variants = data.get("variants") if isinstance(data, Mapping) else None
        if base_dir is not None and isinstance(variants, Mapping):
            data = dict(data, variants={
                k: (dict(v, file=os.path.join(base_dir, str(v["file"])))
                    if isinstance(v, Mapping) and "file" in v and not os.path.isabs(str(v["file"])) else v)
                for k, v in variants.items()})
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown montecarlo key(s) {unknown}; allowed: {sorted(known)}")
        merged = dict(data, **{k: v for k, v in overrides.items() if v is not None})
        if "laws" in merged and isinstance(merged["laws"], str):
            merged["laws"] = [s.strip() for s in merged["laws"].split(",") if s.strip()]
        return cls(**merged)

    def to_dict(self) -> Dict[str, Any]:
        """Plain data (JSON/YAML)."""
        d = asdict(self)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def _variants(raw: Any) -> Dict[str, Dict[str, Any]]:
    """Check and resolve ``variants``: each label to ``{"law", "controller", "gains"}`` (a file's
    law and gains read now, so a study holds what it flies; the file's other fields, its payload
    or delay, are the study's to draw).
    """
    if not isinstance(raw, Mapping):
        raise ConfigError(f"montecarlo variants must map a label to {{law, gains}} or {{file}}, got {raw!r}")
    out: Dict[str, Dict[str, Any]] = {}
    for label, spec in raw.items():
        if not isinstance(label, str) or not re.fullmatch(r"[a-z][a-z0-9_]{0,39}", label):
            raise ConfigError(f"montecarlo variant label {label!r}: lower-case letters, digits and _, "
                              "starting with a letter (it names files and runs)")
        if label in mc_laws():
            raise ConfigError(f"montecarlo variant {label!r} would hide the law of that name; give it a label of "
                              "its own (e.g. lqr_tuned)")
        if not isinstance(spec, Mapping):
            raise ConfigError(f"montecarlo variant {label}: give {{law: NAME, gains: {{...}}}} or {{file: PATH}}, "
                              f"got {spec!r}")
        if set(spec) == {"law", "controller", "gains"} and spec["law"] in (*mc_laws(), spec["controller"]):
            # resolved already (the config in results.json)
            out[label] = {"law": spec["law"], "controller": spec["controller"], "gains": dict(spec["gains"])}
        elif set(spec) == {"file"}:
            sc = load_scenario(str(spec["file"]))   # each registered law is a study law of its name
            out[label] = {"law": sc.controller, "controller": sc.controller, "gains": dict(sc.gains)}
        elif "law" in spec and set(spec) <= {"law", "gains"}:
            law, gains = spec["law"], spec.get("gains", {}) or {}
            if law not in mc_laws():
                raise ConfigError(f"montecarlo variant {label}: law must be one of {sorted(mc_laws())}, got {law!r}")
            if not isinstance(gains, Mapping):
                raise ConfigError(f"montecarlo variant {label}: gains must map gain names to values, got {gains!r}")
            controller, base_gains = mc_laws()[law]
            out[label] = {"law": law, "controller": controller, "gains": dict(base_gains, **gains)}
        else:
            raise ConfigError(f"montecarlo variant {label}: give {{law: NAME, gains: {{...}}}} or {{file: PATH}}, "
                              f"got keys {sorted(spec)}")
        out[label]["gains"] = {k: tuple(v) if isinstance(v, list) else v for k, v in out[label]["gains"].items()}
        try:
            Scenario(controller=out[label]["controller"], gains=out[label]["gains"])
        except ConfigError as exc:
            raise ConfigError(f"montecarlo variant {label}: {exc}") from None
    return out


def law_setup(cfg: MonteCarloConfig, law: str) -> Tuple[str, Dict[str, Any], float]:
    """``(controller, gains, initial yaw)`` of a law or variant of ``cfg`` (a variant starts
    as the law it is built on: FOPID from yaw pi, the others from 0).
    """
    if law in cfg.variants:
        v = cfg.variants[law]
        return v["controller"], dict(v["gains"]), START_YAW.get(v["law"], 0.0)
    controller, gains = mc_laws()[law]
    return controller, dict(gains), START_YAW.get(law, 0.0)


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
    """Every run of the study: ``(law, sample index, scenario)``, law-major."""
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
    """Per law: runs, stable count and rate, quantiles of RMSE and of each control RMS (stable runs)."""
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
    """Fly the study: ``(summary, rows, scenarios by run name)``; one row per run with its law,
    sample, factors and metrics (``stable``, ``rmse``, ``u_rms``, ``fail_step``, ``cause``).

    ``journal`` (:func:`journal`): each run is written to it as its batch ends, and the runs it
    already holds are not flown again.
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
                 by_name: Mapping[str, Scenario], out_dir, *, wall_time: Optional[float] = None) -> Dict[str, Any]:
    """Write ``report.md``, ``results.json``, ``runs.csv``, the figures and ``worst/<law>_<k>.yaml``
    (scenario files ``fo-quad sim --config`` replays exactly) into ``out_dir``; return the
    summary with the files written.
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
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return obj
