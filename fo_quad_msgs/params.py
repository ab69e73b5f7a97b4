"""Parameter specs: range, unit and description of a config field, stated once.

A config dataclass declares each field with :func:`param`; the spec rides in the
field's metadata.  The same spec then checks values in the dataclass
(:func:`check_fields`), builds the ROS parameter descriptors of the nodes
(``fo_quad_msgs.ros.node.declare_dataclass``) and words the error a bad CLI flag, YAML
key or ``ros2 param set`` gets, so the three can never disagree.

Example::

    @dataclass(frozen=True)
    class Gains:
        r: float = param(3.0, lo=0.0, lo_open=True, doc="input weight R")

        def __post_init__(self):
            check_fields(self, "lqr")
"""

from __future__ import annotations

import math
import sys
from dataclasses import MISSING, Field, dataclass, field, fields
from typing import Any, Optional, Tuple

from fo_quad_msgs.errors import ConfigError

__all__ = ["ParamSpec", "param", "param_like", "spec_of", "check_fields", "check_number",
           "MAX_SEED", "check_seed"]

_META = "fo_quad"


@dataclass(frozen=True)
class ParamSpec:
    """What a value of one field may be.

    ``lo``/``hi`` bound numbers (and every entry of a tuple of numbers); ``None`` is
    unbounded.  ``lo_open``/``hi_open`` exclude the bound itself.  ``choices`` lists the
    allowed strings.  ``unit`` is SI (``s``, ``m``, ``rad``, ``N``, ...), empty for
    dimensionless values.
    """

    doc: str = ""
    unit: str = ""
    lo: Optional[float] = None
    hi: Optional[float] = None
    lo_open: bool = False
    hi_open: bool = False
    choices: Tuple[str, ...] = ()
    integer: bool = False

    def range_text(self) -> str:
        """The allowed values in words, e.g. ``in (-1, 1)``, ``> 0``, ``one of ['a', 'b']``."""
        if self.choices:
            return f"one of {list(self.choices)}"
        lo, hi = self.lo, self.hi
        if lo is not None and hi is not None:
            return f"in {'(' if self.lo_open else '['}{lo:g}, {hi:g}{')' if self.hi_open else ']'}"
        if lo is not None:
            return f"{'>' if self.lo_open else '>='} {lo:g}"
        if hi is not None:
            return f"{'<' if self.hi_open else '<='} {hi:g}"
        return "finite"

    def describe(self) -> str:
        """One line for a ROS parameter descriptor or a help text."""
        unit = f" [{self.unit}]" if self.unit else ""
        return f"{self.doc}{unit}; {self.range_text()}"

    def contains(self, v: float) -> bool:
        """Whether the number ``v`` lies in the range (NaN never does)."""
        if v != v:
            return False
        if self.lo is not None and (v < self.lo or (self.lo_open and v == self.lo)):
            return False
        if self.hi is not None and (v > self.hi or (self.hi_open and v == self.hi)):
            return False
        return True

    def check(self, owner: str, name: str, value: Any) -> Any:
        """``value`` if allowed (numbers as float, or int for integer fields), else :class:`ConfigError`."""
        where = f"{owner}.{name}"
        if self.choices:
            if value not in self.choices:
                raise ConfigError(f"{where} must be one of {list(self.choices)}, got {value!r}")
            return value
        if self.integer:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{where} must be an integer {self.range_text()}, got {value!r}")
            if not self.contains(value):
                raise ConfigError(f"{where} must be an integer {self.range_text()}, got {value!r}")
            return value
        v = check_number(where, value)
        if not self.contains(v):
            raise ConfigError(f"{where} must {self._verb()}{self.range_text()}, got {value!r}")
        return v

    def _verb(self) -> str:
        return "be " if (self.lo is None) != (self.hi is None) else "lie "


def check_number(where: str, value: Any) -> float:
    """``value`` as float, or :class:`ConfigError` if it is not a finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{where} must be finite, got {value!r}")
    if 0 < abs(value) < sys.float_info.min:
        # a subnormal number: ROS parameter files cannot carry it (rcl reads it as a string)
        raise ConfigError(f"{where} is too close to 0 ({value!r}, below {sys.float_info.min:g}): write 0 "
                          f"or a number of at least that size")
    return float(value)


#: The largest seed anywhere: a ROS integer parameter is a signed 64-bit integer, so a larger
#: seed could be flown in-process but not by the node graph (nor replayed there).
MAX_SEED = 2**63 - 1


def check_seed(where: str, value: Any) -> int:
    """``value`` as a seed (a whole number in ``0..MAX_SEED``), or :class:`ConfigError`."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_SEED:
        raise ConfigError(f"{where} must be a whole number in 0..{MAX_SEED} (2^63 - 1, what a ROS "
                          f"integer parameter holds), got {value!r}")
    return int(value)


def param(default: Any = MISSING, *, doc: str = "", unit: str = "", lo: Optional[float] = None,
          hi: Optional[float] = None, lo_open: bool = False, hi_open: bool = False,
          choices: Tuple[str, ...] = (), integer: bool = False, default_factory: Any = MISSING) -> Any:
    """A dataclass field carrying its :class:`ParamSpec` (see the module docstring)."""
    spec = ParamSpec(doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open,
                     choices=tuple(choices), integer=integer)
    if default_factory is not MISSING:
        return field(default_factory=default_factory, metadata={_META: spec})
    return field(default=default, metadata={_META: spec})


def param_like(spec: ParamSpec, default: Any) -> Any:
    """A dataclass field with another field's spec: one rule for a value two configs carry."""
    return field(default=default, metadata={_META: spec})


def spec_of(cls_or_field: Any, name: Optional[str] = None) -> Optional[ParamSpec]:
    """The spec of field ``name`` of a dataclass (or of a :class:`dataclasses.Field`), if any."""
    if isinstance(cls_or_field, Field):
        return cls_or_field.metadata.get(_META)
    for f in fields(cls_or_field):
        if f.name == name:
            return f.metadata.get(_META)
    raise KeyError(name)


def check_fields(obj: Any, owner: str, *, skip: Tuple[str, ...] = ()) -> None:
    """Check every field of ``obj`` that has a spec; tuples are checked entry by entry.

    ``None`` passes (optional fields), and so does any value of a field named in ``skip``
    (fields with a rule of their own, checked by the caller).
    """
    for f in fields(obj):
        spec = f.metadata.get(_META)
        value = getattr(obj, f.name)
        if spec is None or value is None or f.name in skip:
            continue
        if isinstance(value, (tuple, list)) and not spec.choices:
            for i, v in enumerate(value):
                spec.check(owner, f"{f.name}[{i}]", v)
        else:
            spec.check(owner, f.name, value)
