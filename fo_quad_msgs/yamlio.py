"""YAML as the project reads it: safe, no duplicate keys, YAML 1.2 numbers.

PyYAML's safe loader keeps the last of two equal keys without a word and reads ``1e0`` or
``1e-3`` as strings (YAML 1.1 wants a dot); both surprise people writing a scenario by hand.
"""

from __future__ import annotations

import re
from typing import Any

import yaml

from fo_quad_msgs.errors import ConfigError

__all__ = ["load_yaml"]


class _Loader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys and reads exponent floats without a dot."""

    def construct_mapping(self, node, deep=False):
        seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue   # the base class reports unhashable keys
            if key in seen:
                raise ConfigError(f"duplicate key {key!r} (line {seen[key] + 1} and line "
                                  f"{key_node.start_mark.line + 1}): give each key once")
            seen[key] = key_node.start_mark.line
        return super().construct_mapping(node, deep=deep)


# YAML 1.2 core schema floats: 1e0, -2.5E-3, .5, 1. (YAML 1.1 needs "1.0e0").
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


#: Values a document may hold once its aliases are expanded (an "alias bomb" of a few lines
#: expands to billions; every check and message would walk them).
MAX_EXPANDED = 1_000_000


def _expanded_size(obj: Any, memo: dict) -> int:
    """How many values ``obj`` holds with shared (aliased) parts counted each time they appear."""
    key = id(obj)
    if key in memo:
        return memo[key]
    memo[key] = 1   # a cycle (recursive alias) counts once
    if isinstance(obj, dict):
        n = 1 + sum(_expanded_size(k, memo) + _expanded_size(v, memo) for k, v in obj.items())
    elif isinstance(obj, (list, tuple)):
        n = 1 + sum(_expanded_size(v, memo) for v in obj)
    else:
        n = 1
    memo[key] = min(n, MAX_EXPANDED + 1)
    return memo[key]


def load_yaml(text: Any, what: str = "YAML") -> Any:
    """Parse ``text`` (a string or a text stream); a malformed document raises ConfigError,
    and so does one that expands (through aliases) to more than :data:`MAX_EXPANDED` values.
    """
    try:
        data = yaml.load(text, Loader=_Loader)
    except ConfigError as exc:
        raise ConfigError(f"{what}: {exc}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{what} is not valid YAML: {str(exc)[:500]}") from None
    except RecursionError:
        raise ConfigError(f"{what} nests too deep") from None
    if _expanded_size(data, {}) > MAX_EXPANDED:
        raise ConfigError(f"{what} expands to more than {MAX_EXPANDED:,} values (YAML aliases?); refused")
    return data
