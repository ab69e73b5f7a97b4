"""Defaults the controllers share with the scenario: one place, read by both.

The scenario (``fo_quad_sim.model.scenario``) takes its controller fields from here and
the controller nodes declare their parameters with them, so a node started by hand and
an in-process run agree without the controllers importing the simulation.
"""

from __future__ import annotations

import math

__all__ = ["CONTROLLER", "BETA", "CONTROL_DT", "YAW_SOURCE", "MAX_TILT"]

CONTROLLER = "rbf_adfobc"   # law of both loops
BETA = 0.5                  # fractional order of RBF-ADFOBC, in (-1, 1)
CONTROL_DT = 0.001          # control period [s]
YAW_SOURCE = "desired"      # yaw of the Eq. 15 inversion: desired (the paper's) | measured
MAX_TILT = math.pi / 2      # tilt limit of the Eq. 15 inversion [rad]
