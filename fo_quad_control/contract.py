"""The controller contract shared by every law, and the registry that names them.

Two loops form the cascade of the paper (Section 3 and Section 6):

* a **position controller** maps the state and the reference to the total thrust
  u1 [N] and the attitude setpoint (phi_d, theta_d, psi_d) [rad];
* an **attitude controller** maps the state and that setpoint to the torques
  u2, u3, u4 [N m].

Both are stepped once per control period ``dt`` with the sampled state (a sequence
of 12 floats in the paper's ordering, see :mod:`fo_quad_control.params`).  ``reset()``
returns a controller to its initial condition.  ``internals()`` returns a flat
``dict[str, float]`` of whatever the law wants to expose for plotting; every name a
loop can ever return is listed in its spec's ``diagnostics`` so a node publishes one fixed
layout (:func:`diagnostics_layout`) whatever law runs and whatever it is swapped to.

Controllers are registered by name (``lqr``, ``fopid``, ``rbf_adfobc``, and every law an
installed plugin adds through the entry-point group ``fo_quad.laws``) so a node or the CLI
builds one from a string with :func:`make_controllers`.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass, fields
from typing import Any, Callable, Dict, Mapping, NamedTuple, Protocol, Sequence, Tuple, runtime_checkable

__all__ = [
    "PositionCommand", "AttitudeSetpoint", "PositionController", "AttitudeController",
    "ControllerSpec", "register", "available", "make_controllers", "REGISTRY", "diagnostics_layout",
    "CASCADE_DIAGNOSTICS", "LOOPS", "PLUGIN_GROUP", "BUILTIN", "LEFT_OUT", "PluginError", "checked_spec",
    "load_plugins", "get_spec",
]

#: What :meth:`CascadePosition.internals <fo_quad_control.laws.cascade.CascadePosition.internals>`
#: returns for every position loop.
CASCADE_DIAGNOSTICS = ("ux", "uy", "uz", "clipped", "clip_count")
#: The two loops, in the order of ``ControllerSpec.diagnostics``.
LOOPS = ("position", "attitude")


class AttitudeSetpoint(NamedTuple):
    """Desired attitude [rad] handed from the position loop to the attitude loop."""

    phi: float
    theta: float
    psi: float


class PositionCommand(NamedTuple):
    """Output of a position controller: thrust [N], attitude setpoint, clip flag."""

    u1: float
    setpoint: AttitudeSetpoint
    clipped: bool = False


@runtime_checkable
class PositionController(Protocol):
    """Outer loop: ``step(t, x, ref) -> PositionCommand``.

    ``t`` is the sample time [s], ``x`` the 12-state, ``ref`` a
    :class:`fo_quad_msgs.reference.RefSample`.
    """

    dt: float

    def reset(self) -> None:
        """Back to the initial state (integrators, estimates, filters)."""

    def step(self, t: float, x: Sequence[float], ref: Any) -> PositionCommand:
        """u1 [N] and the attitude setpoint for the sample at ``t``."""

    def internals(self) -> Dict[str, float]:
        """The last step's internal signals by name (diagnostics)."""


@runtime_checkable
class AttitudeController(Protocol):
    """Inner loop: ``step(t, x, setpoint) -> (u2, u3, u4)`` in N m."""

    dt: float

    def reset(self) -> None:
        """Back to the initial state (integrators, estimates, filters)."""

    def step(self, t: float, x: Sequence[float], sp: AttitudeSetpoint) -> Tuple[float, float, float]:
        """Torques (u2, u3, u4) [N m] for the sample at ``t``."""

    def internals(self) -> Dict[str, float]:
        """The last step's internal signals by name (diagnostics)."""


@dataclass(frozen=True)
class ControllerSpec:
    """How to build the two loops of one named law.

    ``config_type`` is a frozen dataclass with a ``from_dict`` classmethod; the
    factories take ``(config, params, dt, inversion)`` and ``(config, params, dt)``.
    """

    name: str
    config_type: type
    position: Callable[..., PositionController]
    attitude: Callable[..., AttitudeController]
    description: str = ""
    #: Every name ``internals()`` of the position and of the attitude loop can return,
    #: over all of the law's configurations.
    diagnostics: Tuple[Tuple[str, ...], Tuple[str, ...]] = ((), ())

    def takes_beta(self) -> bool:
        """Whether the law has a fractional order ``beta`` (the scenario's ``beta`` then reaches it)."""
        return any(f.name == "beta" for f in fields(self.config_type))

    def overrides(self, gains: Mapping[str, Any], beta: float) -> Dict[str, Any]:
        """The law's config overrides: ``gains`` with the scenario's ``beta`` where the law has one.

        A ``beta`` among the gains wins (per-law settings beat the scenario-wide one).
        """
        out = dict(gains)
        if self.takes_beta():
            out.setdefault("beta", beta)
        return out


REGISTRY: Dict[str, ControllerSpec] = {}


def register(spec: ControllerSpec) -> ControllerSpec:
    """Add a law to the registry (name must be new)."""
    if spec.name in REGISTRY:
        raise ValueError(f"controller {spec.name!r} is already registered")
    REGISTRY[spec.name] = spec
    return spec


#: The entry-point group of law plugins: an installed distribution that declares an entry point
#: here adds a law; the entry point's name is the law's name, its object a :class:`ControllerSpec`
#: or a callable that returns one (docs/writing_a_law.md).
PLUGIN_GROUP = "fo_quad.laws"
#: The laws of fo_quad itself (a plugin may not take their names).
BUILTIN = ("fopid", "lqr", "rbf_adfobc")
#: Names a diagnostics layout gives columns of its own (a law may not report them).
RESERVED_DIAGNOSTICS = ("t", "law", "swap")
#: Plugins found and left out in this process, by name: why (``fo-quad controllers`` lists them).
LEFT_OUT: Dict[str, str] = {}
_LOADED = {"plugins": False}
_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")


class PluginError(ValueError):
    """A law plugin that breaks the contract; the message says how."""


def _ensure_loaded() -> None:
    # Importing the law modules registers them; the installed plugins come once per process.
    from fo_quad_control.laws import fopid, lqr, rbf_adfobc  # noqa: F401

    if not _LOADED["plugins"]:
        _LOADED["plugins"] = True
        load_plugins()


def load_plugins() -> None:
    """Register every law of the entry-point group :data:`PLUGIN_GROUP` that keeps the contract.

    A plugin that fails to import, takes a name already registered or breaks the contract
    (:func:`checked_spec`) is left out, with one line on stderr naming it and the reason; every
    other law works on.
    """
    from importlib.metadata import entry_points

    for ep in sorted(entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
        where = f"{ep.value}" + (f", from {ep.dist.name} {ep.dist.version}" if getattr(ep, "dist", None) else "")
        try:
            if ep.name in REGISTRY:
                owner = "fo_quad's own law" if ep.name in BUILTIN else "a law registered before it"
                raise PluginError(f"the name clashes with {owner} {ep.name!r}")
            try:
                obj = ep.load()
            except Exception as exc:  # a plugin's import may fail in any way
                raise PluginError(f"cannot import it: {type(exc).__name__}: {exc}") from None
            spec = checked_spec(ep.name, obj)
        except PluginError as exc:
            LEFT_OUT[ep.name] = str(exc)
            print(f"fo_quad: law plugin {ep.name!r} ({where}) left out: {exc}", file=sys.stderr)
            continue
        REGISTRY[ep.name] = spec


def checked_spec(name: str, obj: Any) -> ControllerSpec:
    """``obj`` (a :class:`ControllerSpec`, or a callable returning one) as the spec of law
    ``name``, once it keeps the contract, else :class:`PluginError` saying what is wrong.

    Checked: the name (a ROS parameter prefix: lower case, digits, ``_``); the config type (a
    dataclass with a ``from_dict`` classmethod whose every field has a default); the
    diagnostics (two tuples of names, none of :data:`RESERVED_DIAGNOSTICS`); and the loops
    built from the default config: each has ``dt``, ``reset``, ``step`` and ``internals``
    (:class:`PositionController`, :class:`AttitudeController`), one step at hover returns a
    finite thrust and setpoint, and finite torques, and ``internals()`` names only listed
    diagnostics.
    """
    import math

    from dataclasses import MISSING, is_dataclass, replace

    if not _NAME.match(name):
        raise PluginError(f"{name!r} is not a law name (lower case letters, digits and _, a letter first): "
                          f"it prefixes the law's ROS parameters")
    if not isinstance(obj, ControllerSpec) and callable(obj):
        try:
            obj = obj()
        except Exception as exc:
            raise PluginError(f"its factory failed: {type(exc).__name__}: {exc}") from None
    if not isinstance(obj, ControllerSpec):
        raise PluginError(f"the entry point gives a {type(obj).__name__}, not a ControllerSpec "
                          f"(or a callable returning one)")
    spec = obj if obj.name == name else replace(obj, name=name)
    cfg_type = spec.config_type
    if not (isinstance(cfg_type, type) and is_dataclass(cfg_type)):
        raise PluginError(f"config_type {cfg_type!r} is not a dataclass")
    if not callable(getattr(cfg_type, "from_dict", None)):
        raise PluginError(f"config_type {cfg_type.__name__} has no from_dict classmethod "
                          f"(fo_quad_control.config.from_mapping builds one)")
    missing = [f.name for f in fields(cfg_type) if f.default is MISSING and f.default_factory is MISSING]
    if missing:
        raise PluginError(f"config_type {cfg_type.__name__}: fields without a default {missing}")
    diag = spec.diagnostics
    if not (isinstance(diag, tuple) and len(diag) == 2
            and all(isinstance(d, tuple) and all(isinstance(n, str) for n in d) for d in diag)):
        raise PluginError("diagnostics must be two tuples of names: (position loop's, attitude loop's)")
    clash = sorted(n for d in diag for n in d if n in RESERVED_DIAGNOSTICS or n.startswith("active."))
    if clash:
        raise PluginError(f"diagnostics {clash} are the layout's own columns")
    from fo_quad_control.ops.inversion import InversionConfig
    from fo_quad_control.params import NOMINAL
    from fo_quad_msgs.reference import RefSample

    try:
        cfg = cfg_type.from_dict({})
        pos = spec.position(cfg, NOMINAL, 0.001, InversionConfig())
        att = spec.attitude(cfg, NOMINAL, 0.001)
    except Exception as exc:
        raise PluginError(f"its loops cannot be built from the default config: {type(exc).__name__}: {exc}") from None
    for loop, proto, ctl in (("position", PositionController, pos), ("attitude", AttitudeController, att)):
        if not isinstance(ctl, proto):
            lacks = [m for m in ("dt", "reset", "step", "internals") if not hasattr(ctl, m)]
            raise PluginError(f"its {loop} loop ({type(ctl).__name__}) lacks {lacks} of {proto.__name__}")
    x = [0.0] * 12
    zero = (0.0, 0.0, 0.0)
    try:
        pos.reset()
        att.reset()
        cmd = pos.step(0.0, x, RefSample(pos=zero, vel=zero, acc=zero, jerk=zero, yaw=0.0, yaw_rate=0.0))
        out = [float(cmd.u1)] + [float(v) for v in cmd.setpoint]
        tq = [float(v) for v in att.step(0.0, x, AttitudeSetpoint(0.0, 0.0, 0.0))]
        names = (set(pos.internals()), set(att.internals()))
    except Exception as exc:
        raise PluginError(f"a step at hover fails: {type(exc).__name__}: {exc}") from None
    if len(out) != 4 or len(tq) != 3 or not all(math.isfinite(v) for v in out + tq):
        raise PluginError(f"a step at hover gives thrust and setpoint {out} and torques {tq}: "
                          f"4 and 3 finite numbers wanted")
    for loop, got, listed in (("position", names[0], diag[0]), ("attitude", names[1], diag[1])):
        extra = sorted(got - set(listed))
        if extra:
            raise PluginError(f"its {loop} loop's internals() returns {extra}, which its diagnostics do not list")
    return spec


def available() -> list:
    """Names of every registered controller."""
    _ensure_loaded()
    return sorted(REGISTRY)


def diagnostics_layout(loop: str) -> Tuple[str, ...]:
    """The fixed labels of a loop's diagnostics message, sorted.

    ``t`` (the step's time [s]), ``law`` (index of the running law in :func:`available`,
    sorted names), one ``active.<law>`` column per law (1 for the running one, else 0),
    ``swap`` (how many run-time swaps of law or gains the loop has applied: each value is one
    segment of the run) and every name any registered law's loop can return; a name the
    running law does not return is NaN.  The same for the whole run, so a recorded stream
    has one layout.
    """
    i = LOOPS.index(loop)
    names = {"t", "law", "swap"} | {f"active.{n}" for n in available()}
    for spec in REGISTRY.values():
        names.update(spec.diagnostics[i])
    return tuple(sorted(names))


def get_spec(name: str) -> ControllerSpec:
    """Look a law up by name, with a clear error for unknown names."""
    _ensure_loaded()
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"controller must be one of {sorted(REGISTRY)}, got {name!r}") from None


def make_controllers(name: str, *, params: Any, dt: float, inversion: Any,
                     overrides: Mapping[str, Any] | None = None,
                     ) -> Tuple[PositionController, AttitudeController]:
    """Build the position and attitude loops of the law ``name``.

    Parameters
    ----------
    name : str
        Registered name (``lqr``, ``fopid``, ...).
    params : QuadParams
        The controller's *nominal* model (never the plant's true values).
    dt : float
        Control period [s].
    inversion : InversionConfig
        Limits of the Eq. 15 inversion.
    overrides : mapping, optional
        Gains and options of the law, keys of its config dataclass.
    """
    spec = get_spec(name)
    cfg = spec.config_type.from_dict(dict(overrides or {}))
    return spec.position(cfg, params, dt, inversion), spec.attitude(cfg, params, dt)
