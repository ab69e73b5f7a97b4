"""Figures of merit of the paper's tables (the paper's Section 5).

* RMSE: ``sqrt(mean(|p - p_d|^2))`` over the uniform samples with ``t0 <= t < t1``
  (the 3-D distance to the reference, default window 0-30 s).  The samples are the control
  steps, ``t = k control_dt``: what the graph's odometry (and so a bag) holds, and what an
  in-process run is sampled at (:func:`fo_quad_sim.run.runner.control_rows`), so that a run
  gives one figure wherever it is computed.
* Control RMS: ``sqrt(mean(u_i^2))`` of each commanded input over the same window.

An unstable run has no meaningful figure: both are reported as ``inf``.
"""

from __future__ import annotations

import math
from typing import Tuple

import numpy as np

__all__ = ["window_mask", "rmse", "control_rms"]

DEFAULT_WINDOW: Tuple[float, float] = (0.0, 30.0)


def window_mask(t: np.ndarray, window: Tuple[float, float] = DEFAULT_WINDOW) -> np.ndarray:
    """Boolean mask of the samples with ``window[0] <= t < window[1]`` (small tolerance)."""
    t0, t1 = window
    if not t1 > t0:
        raise ValueError(f"metrics window must have t1 > t0, got {window!r}")
    tol = 1e-9
    return (t >= t0 - tol) & (t < t1 - tol)


def rmse(t: np.ndarray, pos: np.ndarray, ref_pos: np.ndarray,
         window: Tuple[float, float] = DEFAULT_WINDOW) -> float:
    """RMSE of the 3-D position error over ``window``; arrays ``(n,)``, ``(n, 3)``, ``(n, 3)``."""
    m = window_mask(np.asarray(t), window)
    if not m.any():
        return math.inf
    err = np.asarray(pos)[m] - np.asarray(ref_pos)[m]
    return float(np.sqrt(np.mean(np.sum(err * err, axis=1))))


def control_rms(t: np.ndarray, u: np.ndarray, window: Tuple[float, float] = DEFAULT_WINDOW) -> list:
    """RMS of each column of ``u`` (shape ``(n, 4)``) over ``window``."""
    m = window_mask(np.asarray(t), window)
    if not m.any():
        return [math.inf] * np.asarray(u).shape[1]
    um = np.asarray(u)[m]
    return [float(v) for v in np.sqrt(np.mean(um * um, axis=0))]
