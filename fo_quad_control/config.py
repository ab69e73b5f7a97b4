"""Helpers for controller config dataclasses: build from dicts with clear errors."""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any, Mapping

from fo_quad_msgs.errors import BatchError, ConfigError

__all__ = ["ConfigError", "BatchError", "from_mapping", "check_finite", "check_positive", "freeze"]


def freeze(v: Any) -> Any:
    """``v`` with every mapping and sequence inside it made a tuple: hashable, for grouping keys."""
    if isinstance(v, dict):
        return tuple(sorted((k, freeze(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(freeze(x) for x in v)
    return v


def check_finite(owner: str, name: str, value: Any) -> float:
    """Return ``value`` as float or raise ConfigError if it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{owner}.{name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{owner}.{name} must be finite, got {value!r}")
    return float(value)


def check_positive(owner: str, name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as float, requiring > 0 (or >= 0 with ``allow_zero``)."""
    v = check_finite(owner, name, value)
    if v < 0 or (v == 0 and not allow_zero):
        rng = ">= 0" if allow_zero else "> 0"
        raise ConfigError(f"{owner}.{name} must be {rng}, got {value!r}")
    return v


def from_mapping(cls: type, data: Mapping[str, Any]) -> Any:
    """Instantiate dataclass ``cls`` from ``data``, rejecting unknown keys by name."""
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"unknown {cls.__name__} key(s) {unknown}; allowed: {sorted(names)}")
    kwargs = {}
    for f in fields(cls):
        if f.name in data:
            value = data[f.name]
            if isinstance(value, list):
                value = tuple(value)
            kwargs[f.name] = value
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError, AttributeError, KeyError) as exc:
        # A value of the wrong shape (None for a list, a string for a number, ...).
        bad = {k: v for k, v in kwargs.items()}
        raise ConfigError(f"invalid {cls.__name__} value(s) {bad}: {exc}") from None
