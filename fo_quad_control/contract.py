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

Controllers are registered by name (``lqr``, ``fopid``, ``rbf_adfobc``) so a node
or the CLI builds one from a string with :func:`make_controllers`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Callable, Dict, Mapping, NamedTuple, Protocol, Sequence, Tuple, runtime_checkable

__all__ = [
    "PositionCommand", "AttitudeSetpoint", "PositionController", "AttitudeController",
    "ControllerSpec", "register", "available", "make_controllers", "REGISTRY", "diagnostics_layout",
    "CASCADE_DIAGNOSTICS", "LOOPS",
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


def _ensure_loaded() -> None:
    # Importing the law modules registers them.
    from fo_quad_control.laws import fopid, lqr, rbf_adfobc  # noqa: F401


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
