"""LQR gains against Table 18 and the scalar closed form."""

import numpy as np
import pytest

from fo_quad_control.laws.lqr import lqr_gain
from fo_quad_control.params import NOMINAL
from fo_quad_sim.study.paper import TABLE18_GAINS

INERTIA = {"x": NOMINAL.m, "y": NOMINAL.m, "z": NOMINAL.m,
           "roll": NOMINAL.Ix, "pitch": NOMINAL.Iy, "yaw": NOMINAL.Iz}


@pytest.mark.parametrize("channel", sorted(TABLE18_GAINS))
def test_table18_to_four_decimals(channel):
    k = lqr_gain(INERTIA[channel], (1000.0, 20.0, 100.0), 3.0)
    np.testing.assert_allclose(np.round(k, 4), TABLE18_GAINS[channel], atol=0, rtol=0)


def test_integral_gain_closed_form():
    # The integrator gain of a triple with xi' = -e is -sqrt(q3 / r), whatever the inertia.
    for inertia in (0.1, 1.0, 7.0):
        k = lqr_gain(inertia, (5.0, 2.0, 12.0), 0.5)
        assert k[2] == pytest.approx(-np.sqrt(12.0 / 0.5), rel=1e-9)
