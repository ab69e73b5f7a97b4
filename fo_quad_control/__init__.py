"""fo_quad_control: fractional operators and control laws of fo_quad.

Modules: :mod:`fractional` (Oustaloup and Grünwald-Letnikov D^beta),
:mod:`contract` (controller protocols and registry), :mod:`inversion` (Eq. 15),
:mod:`cascade` (shared loop pieces), :mod:`lqr` and :mod:`fopid` (the Section 6
baselines).  None of them imports rclpy.
"""
