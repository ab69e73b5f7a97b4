"""What ``fo-quad tune`` tunes, on what, and how: :class:`TuneConfig` and its :class:`Param`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import check_seed, spec_of
from fo_quad_sim.model.scenario import Scenario, scenario_from_mapping

__all__ = ["Param", "TuneConfig", "AGGREGATES", "MAX_POPULATION", "MAX_GENERATIONS"]

#: How a candidate's per-scenario costs make its cost (``aggregate`` of a tune config).
AGGREGATES: Dict[str, Callable[[Sequence[float]], float]] = {"mean": np.mean, "max": np.max}


@dataclass(frozen=True)
class Param:
    """One tuned parameter: ``name`` (a field of the law's config, ``name[i]`` for entry i of a
    vector), bounds and scale.
    """

    name: str
    low: float
    high: float
    scale: str = "linear"

    def __post_init__(self) -> None:
        if self.scale not in ("linear", "log"):
            raise ConfigError(f"tune parameter {self.name}: scale must be linear or log, got {self.scale!r}")
        ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                 for v in (self.low, self.high))
        if not ok or not self.low < self.high or (self.scale == "log" and self.low <= 0):
            raise ConfigError(f"tune parameter {self.name}: need finite low < high (> 0 on a log scale), "
                              f"got [{self.low!r}, {self.high!r}]")

    def value(self, u: float) -> float:
        """The parameter at unit coordinate ``u`` in [0, 1]."""
        u = min(1.0, max(0.0, float(u)))
        if u in (0.0, 1.0):   # the bounds themselves, exactly (exp(log(b)) may round off b)
            return float(self.high if u == 1.0 else self.low)
        if self.scale == "log":
            v = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            v = self.low + u * (self.high - self.low)
        return float(min(self.high, max(self.low, v)))   # exp and log may round past a bound

    def unit(self, v: float) -> float:
        """The unit coordinate of value ``v``."""
        if self.scale == "log":
            return (math.log(v) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (v - self.low) / (self.high - self.low)


def _check_param(law: str, p: "Param", base: str, default: Any, spec: Any) -> None:
    """A tuned parameter names one number of the law: an entry of a vector gain by its index, a
    scalar gain without one, with bounds inside the gain's own range.
    """
    indexed = "[" in p.name
    if isinstance(default, (list, tuple)):
        if not indexed:
            raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} is a vector of {len(default)}; tune its "
                              f"entries by index, {base}[0]..{base}[{len(default) - 1}]")
        idx = p.name[len(base):]
        if not (idx.startswith("[") and idx.endswith("]") and idx[1:-1].isdigit()):
            raise ConfigError(f"tune parameter {p.name!r}: write an entry as {base}[i], i a whole number")
        if not int(idx[1:-1]) < len(default):
            raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} has {len(default)} entries, "
                              f"{base}[0]..{base}[{len(default) - 1}]")
    elif indexed:
        raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} is a single number, not a vector; "
                          f"name it {base}")
    elif isinstance(default, bool) or not isinstance(default, (int, float)):
        raise ConfigError(f"tune parameter {p.name!r}: {law}.{base} is not a number ({default!r}); "
                          "only numeric gains can be tuned")
    if spec is not None and not (spec.contains(p.low) and spec.contains(p.high)):
        raise ConfigError(f"tune parameter {p.name!r}: bounds [{p.low:g}, {p.high:g}] leave {law}.{base}'s own "
                          f"range ({spec.range_text()})")


#: Bounds of a tune's size: a generation flies ``population`` candidates on every scenario.
MAX_POPULATION = 10_000
MAX_GENERATIONS = 100_000


@dataclass(frozen=True)
class TuneConfig:
    """What to tune, on what, and how (see the module docstring and config/tune_*.yaml).

    Attributes
    ----------
    law : str
        The law whose gains are tuned.
    params : tuple of Param
        The tuned gains, each with its bounds and scale.
    scenarios : tuple of mapping
        Scenario fields of each run a candidate flies.
    u_weight : float
        Weight of the mean control RMS in a stable run's cost, beside its RMSE.
    unstable_penalty : float
        Scale of a diverged run's cost, ``unstable_penalty * (2 - fraction flown)``.
    optimizer : str
        ``de`` or ``pso``.
    generations, population : int
        Generations to run, and candidates in each.
    seed : int
        The optimizer's seed.
    duration : float, optional
        Overrides every scenario's duration (and window) [s].
    base_gains : mapping
        Fixed gains beside the tuned ones.
    samples : mapping
        ``{count, seed, Monte Carlo ranges}``: sampled scenarios flown too.
    aggregate : str
        A candidate's cost over its scenarios: ``mean`` or ``max`` (the worst).
    """

    law: str
    params: Tuple[Param, ...]
    scenarios: Tuple[Mapping[str, Any], ...] = ({},)
    u_weight: float = 0.0
    unstable_penalty: float = 100.0
    optimizer: str = "de"
    generations: int = 20
    population: int = 32
    seed: int = 0
    duration: Optional[float] = None     # overrides every scenario's duration (and window)
    base_gains: Mapping[str, Any] = field(default_factory=dict)   # fixed gains beside the tuned ones
    samples: Mapping[str, Any] = field(default_factory=dict)      # {count, seed, Monte Carlo ranges}; flown too
    aggregate: str = "mean"              # a candidate's cost over its scenarios: mean or max (the worst)

    def __post_init__(self) -> None:
        from fo_quad_control.contract import get_spec

        try:
            spec = get_spec(self.law)
        except Exception as exc:
            raise ConfigError(f"tune law: {exc}") from None
        if not self.params:
            raise ConfigError("tune needs at least one parameter")
        if self.optimizer not in ("de", "pso"):
            raise ConfigError(f"tune optimizer must be de or pso, got {self.optimizer!r}")
        if not isinstance(self.aggregate, str) or self.aggregate not in AGGREGATES:
            raise ConfigError(f"tune aggregate must be mean or max, got {self.aggregate!r}")
        for name, lo, hi in (("generations", 1, MAX_GENERATIONS), ("population", 5, MAX_POPULATION)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                cost = "; a generation flies population x scenarios runs" if name == "population" else ""
                raise ConfigError(f"tune {name} must be a whole number in {lo}..{hi}, got {v!r}{cost}")
        check_seed("tune seed", self.seed)
        if not (isinstance(self.u_weight, (int, float)) and self.u_weight >= 0):
            raise ConfigError(f"tune u_weight must be >= 0, got {self.u_weight!r}")
        if not (isinstance(self.unstable_penalty, (int, float)) and self.unstable_penalty > 0):
            raise ConfigError(f"tune unstable_penalty must be > 0, got {self.unstable_penalty!r}")
        if not isinstance(self.samples, Mapping):
            raise ConfigError(f"tune samples must be a mapping {{count, seed, ...}}, got {self.samples!r}")
        if not self.scenarios and not self.samples:
            raise ConfigError("tune needs at least one scenario (scenarios or samples)")
        # every parameter names a field of the law, and the scenarios and gains build
        fields_ = set(spec.config_type.__dataclass_fields__)
        defaults_ = spec.config_type()
        for p in self.params:
            base = p.name.split("[", 1)[0]
            if base not in fields_:
                raise ConfigError(f"tune parameter {p.name!r}: {self.law} has no gain {base!r} "
                                  f"(its gains: {sorted(f for f in fields_ if not f.startswith('_'))})")
            _check_param(self.law, p, base, getattr(defaults_, base), spec_of(spec.config_type, base))
        self.scenario_list()
        # the corners of the box and its middle make valid gains of the law (checked before any run)
        for corner in (0.0, 0.5, 1.0):
            gains = self.gains_of([corner] * len(self.params))
            try:
                spec.config_type.from_dict(dict(gains))
            except (ConfigError, TypeError, ValueError) as exc:
                raise ConfigError(f"tune params: at the {'low' if corner == 0 else 'middle' if corner else 'high'} "
                                  f"end of every range the gains are refused by {self.law}: {exc}") from None

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], **overrides: Any) -> "TuneConfig":
        """From a YAML mapping (``tune:`` or top level); ``overrides`` (CLI flags) win when not None."""
        if "tune" in data and len(data) == 1:
            data = data["tune"]
        if not isinstance(data, Mapping) or not data:
            raise ConfigError(f"the tune: section is empty or not a mapping (got {data!r}); it needs at least "
                              "law and params")
        data = dict(data, **{k: v for k, v in overrides.items() if v is not None})
        known = {"law", "params", "scenarios", "u_weight", "unstable_penalty", "optimizer", "generations",
                 "population", "seed", "duration", "base_gains", "samples", "aggregate"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown tune key(s) {unknown}; allowed: {sorted(known)}")
        if "law" not in data or "params" not in data:
            raise ConfigError("tune needs law and params")
        raw = data["params"]
        if not isinstance(raw, Mapping):
            raise ConfigError("tune params must map each name to [low, high] or [low, high, log]")
        params = []
        for name, spec in raw.items():
            if isinstance(spec, Mapping):
                params.append(Param(str(name), spec.get("low"), spec.get("high"), spec.get("scale", "linear")))
            elif isinstance(spec, (list, tuple)) and len(spec) in (2, 3):
                params.append(Param(str(name), spec[0], spec[1], spec[2] if len(spec) == 3 else "linear"))
            else:
                raise ConfigError(f"tune parameter {name}: give [low, high] or [low, high, log], got {spec!r}")
        scs = data.get("scenarios", [] if data.get("samples") else [{}])
        if not isinstance(scs, (list, tuple)) or not all(isinstance(s, Mapping) for s in scs):
            raise ConfigError("tune scenarios must be a list of scenario mappings")
        kw = {k: v for k, v in data.items() if k not in ("params", "scenarios")}
        return cls(params=tuple(params), scenarios=tuple(dict(s) for s in scs), **kw)

    def gains_of(self, u: Sequence[float]) -> Dict[str, Any]:
        """The law's gains for unit coordinates ``u`` (fixed gains first, then the tuned ones)."""
        from fo_quad_control.contract import get_spec

        cfg = get_spec(self.law).config_type()
        gains: Dict[str, Any] = dict(self.base_gains)
        for p, x in zip(self.params, u):
            v = p.value(x)
            if "[" in p.name:
                base, idx = p.name[:-1].split("[", 1)
                cur = list(gains.get(base, getattr(cfg, base)))
                cur[int(idx)] = v
                gains[base] = tuple(cur)
            else:
                gains[p.name] = v
        return gains

    def sample_study(self):
        """The Monte Carlo study whose samples the tune flies besides its scenarios (None without
        ``samples``): ``count`` vehicles from ``seed`` (default 0), drawn from the study's
        distributions (``mass``, ``inertia``, ``payload``, ``tau``, ``gust``, ``jitter``,
        ``noise``; the defaults of ``fo-quad montecarlo`` where not given).  Sample ``i`` is
        the ``i``-th vehicle of ``fo-quad montecarlo --seed SEED`` with the same ranges, so a
        tune on seed 1 can be checked on the study's seed 0.
        """
        if not self.samples:
            return None
        from fo_quad_sim.study.montecarlo import MonteCarloConfig

        s = dict(self.samples)
        ranges = {"mass", "inertia", "payload", "tau", "gust", "jitter", "noise"}
        unknown = sorted(set(s) - ranges - {"count", "seed"})
        if unknown:
            raise ConfigError(f"unknown tune samples key(s) {unknown}; allowed: {sorted(ranges | {'count', 'seed'})}")
        count = s.pop("count", None)
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 10_000:
            raise ConfigError(f"tune samples count must be a whole number in 1..10000, got {count!r}")
        try:
            return MonteCarloConfig(samples=count, seed=s.pop("seed", 0), laws=(self.law,),
                                    duration=30.0 if self.duration is None else self.duration, **s)
        except ConfigError as exc:
            raise ConfigError(f"tune samples: {exc}") from None

    def scenario_list(self) -> List[Scenario]:
        """The scenarios (the law set on each; ``duration`` applied), then the samples' vehicles."""
        out = []
        for i, m in enumerate(self.scenarios):
            m = dict(m)
            if self.duration is not None:
                m["duration"] = self.duration
                m.setdefault("window", (0.0, min(30.0, self.duration)))
            try:
                out.append(scenario_from_mapping(dict(m, controller=self.law)))
            except (ConfigError, ValueError) as exc:
                raise ConfigError(f"tune scenario {i + 1}: {exc}") from None
        mc = self.sample_study()
        if mc is not None:
            from fo_quad_sim.study.montecarlo import sample_factors, scenario_of

            out += [scenario_of(mc, self.law, i, f) for i, f in enumerate(sample_factors(mc))]
        return out

