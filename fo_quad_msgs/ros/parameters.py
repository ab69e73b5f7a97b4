"""ROS parameters of the fo_quad nodes: descriptors from our parameter specs, declaration of a
config dataclass, and the checks of a set that names what it refuses.
"""

from __future__ import annotations

from dataclasses import MISSING, fields
from typing import Any, Dict, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType as T
from rcl_interfaces.msg import SetParametersResult

from fo_quad_msgs.params import ParamSpec, spec_of

__all__ = ["param_value", "descriptor", "declare", "declare_dataclass", "LIVE_PARAMETERS", "ParametersMixin"]

def _ros_type(value: Any):
    if isinstance(value, bool):
        return T.PARAMETER_BOOL
    if isinstance(value, int):
        return T.PARAMETER_INTEGER
    if isinstance(value, float):
        return T.PARAMETER_DOUBLE
    if isinstance(value, str):
        return T.PARAMETER_STRING
    if isinstance(value, (tuple, list)):
        if value and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return T.PARAMETER_INTEGER_ARRAY
        if value and all(isinstance(v, str) for v in value):
            return T.PARAMETER_STRING_ARRAY
        return T.PARAMETER_DOUBLE_ARRAY
    raise TypeError(f"no ROS parameter type for {value!r}")


def param_value(value: Any) -> Any:
    """A ROS parameter value as a plain Python value (arrays become tuples)."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, list):
        return tuple(value)
    return value


def descriptor(name: str, default: Any, description: str = "", spec: Optional[ParamSpec] = None, *,
               read_only: bool = False) -> ParameterDescriptor:
    """The ROS descriptor of one parameter: type, description and, from ``spec``, its range.

    ROS ranges are closed, so an open bound (``beta`` in (-1, 1)) is stated in the
    description and enforced by the law's own check when the value is set.
    """
    text = description if spec is None else (f"{description}: " if description else "") + spec.describe()
    desc = ParameterDescriptor(description=text, type=_ros_type(default), read_only=read_only)
    if spec is None or spec.lo is None or spec.hi is None:
        return desc
    if isinstance(default, float) or (isinstance(default, (list, tuple)) and default
                                      and isinstance(default[0], float)):
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi))]
    elif isinstance(default, int) and not isinstance(default, bool):
        desc.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi))]
    return desc


def declare(node, name: str, default: Any, description: str = "", *, spec: Optional[ParamSpec] = None,
            read_only: bool = False) -> Any:
    """Declare one parameter with its descriptor (type, description, range from ``spec``)."""
    if isinstance(default, tuple):
        default = list(default)
    desc = descriptor(name, default, description, spec, read_only=read_only)
    return param_value(node.declare_parameter(name, default, desc).value)


def declare_dataclass(node, prefix: str, cls: type, *, skip: Sequence[str] = ()) -> Dict[str, Any]:
    """Declare every field of a config dataclass as ``prefix.field``; return the values.

    Each descriptor comes from the field's :class:`~fo_quad_msgs.params.ParamSpec`; fields
    named in ``skip`` are left out (the node carries them as parameters of its own).
    """
    out = {}
    for f in fields(cls):
        if f.name.startswith("_") or f.name in skip:
            continue
        default = f.default if f.default is not MISSING else f.default_factory()  # type: ignore[misc]
        spec = spec_of(f)
        if f.name in getattr(cls, "TEXT_FIELDS", ()):   # a mapping carried as JSON/YAML text
            out[f.name] = declare(node, f"{prefix}.{f.name}", "", (spec.doc if spec else f.name)
                                  + "; JSON/YAML text, '' for none")
            continue
        if default is None or isinstance(default, dict) or (isinstance(default, float) and default != default):
            continue  # no ROS parameter type
        out[f.name] = declare(node, f"{prefix}.{f.name}", default, "" if spec else f"{cls.__name__}.{f.name}",
                              spec=spec)
    return out


#: Parameters of every node that take effect when set on a running node (read when used).
LIVE_PARAMETERS = frozenset({"startup_timeout", "stall_timeout", "use_sim_time"})


def _did_you_mean(name: str, known: Sequence[str]) -> str:
    """`` (did you mean 'x'?)`` for the known name closest to a mistyped ``name``, or ``""``."""
    import difflib

    m = difflib.get_close_matches(name, known, n=1)
    return f" (did you mean {m[0]!r}?)" if m else ""


class ParametersMixin:
    """The parameter checks of a fo_quad node (mixed into :class:`~fo_quad_msgs.ros.node.FoQuadNode`)."""

    def _check_undeclared_parameters(self, parameter_list) -> None:
        """Refuse a set of a parameter the node does not have, naming it (and its likely
        intended name): rclpy's own check names none (``undeclared parameter(s): []``).
        """
        unknown = [p.name for p in parameter_list if p.name not in self._parameters]
        if unknown and not self._allow_undeclared_parameters:
            from rclpy.exceptions import ParameterNotDeclaredException

            known = sorted(self._parameters)
            hints = [repr(n) + _did_you_mean(n, known) for n in unknown]
            raise ParameterNotDeclaredException(
                f"{', '.join(hints)}: {self.get_name()} has no such parameter; `ros2 param list "
                f"{self.get_fully_qualified_name()}` lists its {len(known)} parameters")

    def refuse_fixed_parameters(self, live: frozenset = LIVE_PARAMETERS) -> None:
        """Reject a set (``ros2 param set``) of every parameter but ``live``, with the reason:
        the node reads them once, at start, so rclpy's default acceptance would report a change
        that never happens.  Call it after the last ``declare``; a live parameter's own value
        check is a callback of the node's.
        """
        def check(params):
            for p in params:
                if p.name not in live:
                    return SetParametersResult(successful=False, reason=(
                        f"{p.name} is fixed for a run; restart the {self.get_name()} to change it"))
            return SetParametersResult(successful=True)
        self.add_on_set_parameters_callback(check)

    def warn_unknown_overrides(self) -> None:
        """Warn of each parameter given at start (``-p``, ``--params-file``) that the node does
        not have, with its likely intended name: rclpy ignores such a value without a word, so
        ``-p duraton:=5`` would run the default.
        """
        known = sorted(self._parameters)
        for n in sorted(n for n in self._parameter_overrides if n not in self._parameters):
            self.get_logger().warning(
                f"parameter {n!r} given at start is ignored: {self.get_name()} has no such parameter"
                + (_did_you_mean(n, known)
                   or f"; `ros2 param list {self.get_fully_qualified_name()}` lists the {len(known)} it has"))

