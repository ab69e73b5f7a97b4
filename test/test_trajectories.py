"""Trajectories: closed-form derivatives against finite differences; disturbances."""

import math

import numpy as np
import pytest

from fo_quad_sim.model.disturbances import DisturbanceSet, Gust, make_disturbance
from fo_quad_sim.model.trajectories import TRAJECTORIES, Helix, make_trajectory


@pytest.mark.parametrize("name", sorted(TRAJECTORIES))
def test_derivatives_consistent(name):
    traj = make_trajectory(name)
    h = 1e-5
    for t in (0.3, 2.0, 7.7):
        a, b = traj(t - h), traj(t + h)
        mid = traj(t)
        for lo, hi, d in ((a.pos, b.pos, mid.vel), (a.vel, b.vel, mid.acc), (a.acc, b.acc, mid.jerk)):
            fd = [(y - x) / (2 * h) for x, y in zip(lo, hi)]
            assert fd == pytest.approx(list(d), abs=1e-6)


def test_helix_is_the_papers():
    r = Helix()(1.0)
    assert r.pos == pytest.approx((4 * math.sin(0.5), 4 * math.cos(0.5), 0.2))
    assert r.yaw == math.pi


def test_disturbances():
    d = DisturbanceSet([make_disturbance({"kind": "constant", "channel": 3, "value": 2.0}),
                        make_disturbance({"kind": "step", "channel": 1, "value": 1.0, "t0": 1.0}),
                        make_disturbance({"kind": "sine", "channel": 4, "amplitude": 2.0, "freq": 0.25})])
    assert d(0.5) == pytest.approx([0, 0, 2.0, 2 * math.sin(math.pi / 4), 0, 0])
    assert d(1.0)[0] == 1.0
    g1, g2 = Gust(channel=1, rms=0.5, seed=4), Gust(channel=1, rms=0.5, seed=4)
    ts = np.arange(0, 200, 0.01)
    v = np.array([g1(t) for t in ts])
    assert np.array_equal(v, [g2(t) for t in ts])
    assert np.sqrt(np.mean(v ** 2)) == pytest.approx(0.5, rel=0.2)
    assert not np.array_equal(v, [Gust(channel=1, rms=0.5, seed=5)(t) for t in ts])
    with pytest.raises(ValueError, match="channel must be 1..6"):
        make_disturbance({"kind": "constant", "channel": 7, "value": 1})
    with pytest.raises(ValueError, match="kind must be one of"):
        make_disturbance({"kind": "tornado", "channel": 1})
