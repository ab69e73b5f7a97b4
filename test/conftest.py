"""Shared test helpers."""

import math
import os as _os

import pytest

from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.run.runner import simulate


@pytest.fixture(scope="session")
def run_cache():
    """Memoized in-process runs, keyed by the scenario's fields (runs are deterministic)."""
    cache = {}

    def run(**kw):
        key = tuple(sorted((k, repr(v)) for k, v in kw.items()))
        if key not in cache:
            cache[key] = simulate(Scenario(**kw))
        return cache[key]

    return run


PI = math.pi


# Every ROS process the tests start, and the tests themselves, keep DDS on loopback.
_os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture
def ros_domain():
    """A ROS_DOMAIN_ID of this test's own (leased), with the loopback profile set."""
    from fo_quad_sim.launch.bringup import DomainLease, graph_env

    with DomainLease() as lease:
        env = graph_env(lease.domain)
        keys = ("ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
                "ROS_AUTOMATIC_DISCOVERY_RANGE")
        saved = {k: _os.environ.get(k) for k in keys}
        _os.environ.update({k: env[k] for k in keys})
        try:
            yield lease.domain
        finally:
            for k, v in saved.items():
                if v is None:
                    _os.environ.pop(k, None)
                else:
                    _os.environ[k] = v
