"""What a Monte Carlo study samples and flies: :class:`MonteCarloConfig`, its ranges and the
laws and variants it may fly (the study itself: :mod:`~fo_quad_sim.study.montecarlo`).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Dict, Mapping, Optional, Tuple

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import check_seed
from fo_quad_sim.model.scenario import Scenario, load_scenario
from fo_quad_sim.study.sweep import LAWS, START_YAW

__all__ = ["MonteCarloConfig", "FACTORS", "QUANTILES", "MC_LAWS", "mc_laws", "law_setup", "DRAWN"]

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
    """What a Monte Carlo study samples and flies (see the module docstring).

    Attributes
    ----------
    samples : int
        Draws per law (1..1e6); every law flies the same draws.
    seed : int
        Seed of the draws.
    laws : tuple of str
        Laws flown (the sweeps' labels, and ``rbf_adfobc_paper``), then every variant.
    mass, inertia : float
        Half-widths of the uniform factors on the mass and on each of Ix, Iy, Iz, in [0, 1).
    payload, tau : tuple of 2 floats
        Ranges of the payload d3 [m/s^2] and of the thrust delay [s], drawn uniform.
    gust : float
        Largest RMS of each of the d1..d3 gusts [m/s^2] (each drawn uniform in [0, gust]).
    jitter : tuple of 2 floats
        Range of the largest extra delay a command may get [s].
    noise : dict
        Largest measurement-noise sigma per state channel (each sample scales it).
    duration, dt : float
        Length of each run and the plant step [s].
    worst : int
        Worst cases kept per law, as scenario files.
    extra : dict
        Any other Scenario fields, set on every run.
    variants : dict
        Label -> ``{law, gains}`` or ``{file}``: more laws flown beside ``laws``.
    """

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
