"""Transport-delay queue: exact step delays, per channel."""

import pytest

from fo_quad_sim.model.delay import DelayLine, delay_steps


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
