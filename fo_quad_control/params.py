"""Physical parameters of the quadrotor (Table 1 of the paper)."""

from __future__ import annotations

from dataclasses import dataclass, replace

__all__ = ["QuadParams", "NOMINAL"]


@dataclass(frozen=True)
class QuadParams:
    """Nominal quadrotor parameters, Table 1.

    Attributes
    ----------
    m : float
        Mass [kg].
    Ix, Iy, Iz : float
        Principal moments of inertia [kg m^2].
    l : float
        Arm length, centre of mass to rotor axis [m].
    b : float
        Lift coefficient [N s^2].
    d : float
        Drag (yaw-moment) coefficient [N m s^2].
    g : float
        Gravitational acceleration [m/s^2], world z points up.
    """

    m: float = 0.53
    Ix: float = 6.228e-3
    Iy: float = 6.228e-3
    Iz: float = 1.121e-2
    l: float = 0.232  # noqa: E741 (the paper's symbol)
    b: float = 3.13e-5
    d: float = 7.5e-7
    g: float = 9.8

    def __post_init__(self) -> None:
        for name in ("m", "Ix", "Iy", "Iz", "l", "b", "d", "g"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0 and value < float("inf")):
                raise ValueError(f"QuadParams.{name} must be a finite positive number, got {value!r}")

    @property
    def hover_thrust(self) -> float:
        """Thrust that balances gravity, m*g [N]."""
        return self.m * self.g

    def with_mismatch(self, **overrides: float) -> "QuadParams":
        """Return a copy with some parameters replaced (plant/model mismatch)."""
        return replace(self, **overrides)


NOMINAL = QuadParams()
