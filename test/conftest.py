"""Shared test helpers."""

import math

import pytest

from fo_quad_sim.runner import simulate
from fo_quad_sim.scenario import Scenario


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
