"""fo_quad_sim: the simulated world and the tools around it, the top layer.

:mod:`.model` (Eq. 11 dynamics, delay line, disturbances, trajectories, the plant and
the scenario), :mod:`.run` (in-process and batched closed loops, metrics),
:mod:`.offline` (bag I/O, analysis, plots), :mod:`.study` (the paper's grids, margins,
report), :mod:`.ros` (plant, reference, recorder and replay nodes), :mod:`.launch`
(the bringup) and :mod:`.cli` (``fo-quad``).  Only :mod:`.ros` imports rclpy; the
CLI and the bringup reach it inside the functions that need it.
"""
