"""Transport-delay queue: exact step delays, per channel; time-varying delay and jitter."""

import math

import numpy as np
import pytest

from fo_quad_sim.model.delay import DelayLine, delay_steps, transport_lags


@pytest.mark.parametrize("tau,channels", [(0.05, (0,)), (0.1, (0, 2)), (0.003, (1, 2, 3))])
def test_step_comes_out_exactly_n_steps_later(tau, channels):
    dt = 1e-3
    n = round(tau / dt)
    taus = [tau if i in channels else 0.0 for i in range(4)]
    line = DelayLine(taus, dt, initial=(5.0, 0.0, 0.0, 0.0))
    k_step = 7
    outs = []
    for k in range(k_step + n + 20):
        u = [10.0, 1.0, 2.0, 3.0] if k >= k_step else [0.0, 0.0, 0.0, 0.0]
        outs.append(line.step(u))
    for i in range(4):
        col = [o[i] for o in outs]
        if i in channels:
            hist = [5.0, 0.0, 0.0, 0.0][i]
            assert col[:n] == [hist] * n                       # initial history
            assert col[n:k_step + n] == [0.0] * k_step         # pre-step input, delayed
            assert col[k_step + n - 1] != col[k_step + n]
            assert all(c == [10.0, 1.0, 2.0, 3.0][i] for c in col[k_step + n:])
        else:
            assert col[k_step] == [10.0, 1.0, 2.0, 3.0][i] and col[k_step - 1] == 0.0


def test_reset_restores_history():
    line = DelayLine([0.002, 0, 0, 0], 1e-3, initial=(4.0, 0, 0, 0))
    line.step([1, 0, 0, 0])
    line.step([2, 0, 0, 0])
    assert line.step([3, 0, 0, 0])[0] == 1
    line.reset()
    assert line.step([9, 0, 0, 0])[0] == 4.0


def test_bad_delays():
    with pytest.raises(ValueError, match="integer multiple"):
        delay_steps(0.0015, 1e-3)
    with pytest.raises(ValueError, match=">= 0"):
        delay_steps(-0.01, 1e-3)
    with pytest.raises(ValueError, match="finite"):
        delay_steps(float("nan"), 1e-3)
    assert delay_steps(0.3, 1e-4) == 3000


# ---- time-varying delay ---------------------------------------------------------------

def _through(lags, n, initial=-1.0):
    line = DelayLine([0.0, 0.0, 0.0, 0.0], 1.0, initial=(initial, 0, 0, 0), lags=[lags, None, None, None])
    return [line.step([float(k), 0, 0, 0])[0] for k in range(n)]


def test_a_shrinking_delay_skips_to_the_newest_command_that_arrived():
    # Worked by hand (dt = 1 s): commands 0..3 travel 2 steps, 4.. travel 0. Arrivals:
    # 0->2, 1->3, 2->4, 3->5, then 4 would arrive at 4 but may not pass 3, so at 5; 5->5, 6->6.
    # Step 5 receives 3, 4 and 5 at once and applies 5: 3 and 4 are never applied.
    lags = transport_lags(8, 1.0, 2.0, ((4.0, 0.0),))
    assert lags.tolist() == [1, 2, 2, 2, 2, 0, 0, 0]
    assert _through(lags, 8) == [-1.0, -1.0, 0.0, 1.0, 2.0, 5.0, 6.0, 7.0]


def test_a_growing_delay_holds_the_last_command_and_keeps_the_order():
    # Commands 0..3 travel 0 steps, 4.. travel 2: nothing arrives at steps 4 and 5, which
    # hold command 3; then 4 arrives at 6, 5 at 7.
    lags = transport_lags(8, 1.0, 0.0, ((4.0, 2.0),))
    assert _through(lags, 8) == [0.0, 1.0, 2.0, 3.0, 3.0, 3.0, 4.0, 5.0]


def test_a_constant_table_equals_the_fixed_line():
    n, dt = 300, 1e-3
    fixed = DelayLine([0.05, 0, 0, 0], dt, initial=(7.0, 0, 0, 0))
    table = np.full(n, 50)
    table[:50] = np.arange(1, 51)        # nothing arrived yet: the initial history
    varying = DelayLine([0.0, 0, 0, 0], dt, initial=(7.0, 0, 0, 0), lags=[table, None, None, None])
    assert transport_lags(n, dt, 0.05, ((0.0, 0.05),)).tolist() == table.tolist()
    for k in range(n):
        u = [math.sin(0.1 * k), 0, 0, 0]
        assert fixed.step(u) == varying.step(u)


def test_jitter_is_seeded_bounded_and_never_reorders():
    n, dt = 5000, 1e-3
    a = transport_lags(n, dt, 0.02, (), jitter=0.01, seed=4)
    assert np.array_equal(a, transport_lags(n, dt, 0.02, (), jitter=0.01, seed=4))
    assert not np.array_equal(a, transport_lags(n, dt, 0.02, (), jitter=0.01, seed=5))
    k = np.arange(n)
    src = k - a
    assert np.all(np.diff(src) >= 0)                # the applied command never goes back in time
    live = src >= 0
    assert a[live].min() >= 20 and a[live].max() <= 30     # tau + [0, jitter], in steps
    # A command never arrives before an older one, so it may wait past its own delay, but the
    # newest arrival is at most tau + jitter old; the whole range occurs.
    assert set(np.unique(a[live])) == set(range(20, 31))


def test_bad_schedules_and_jitter():
    with pytest.raises(ValueError, match="increasing"):
        transport_lags(10, 1e-3, 0.0, ((0.5, 0.01), (0.4, 0.02)))
    with pytest.raises(ValueError, match="integer multiple"):
        transport_lags(10, 1e-3, 0.0, ((0.5, 0.0105),))
    with pytest.raises(ValueError, match="jitter"):
        transport_lags(10, 1e-3, 0.0, (), jitter=0.0005)
    assert transport_lags(10, 1e-3, 0.05) is None     # constant: no table
