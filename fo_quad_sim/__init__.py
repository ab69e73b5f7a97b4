"""fo_quad_sim: the simulated world of fo_quad.

Modules: :mod:`params` (Table 1), :mod:`dynamics` (Eq. 11, RK4), :mod:`delay`
(transport-delay queue), :mod:`disturbances` (d1..d6), :mod:`trajectories` (the
helix and others), :mod:`scenario` (validated run configuration), :mod:`runner`
(in-process closed loop), :mod:`metrics` (RMSE and control RMS), :mod:`cli`.
None of them imports rclpy.
"""
