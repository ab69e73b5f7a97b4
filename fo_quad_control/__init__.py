"""fo_quad_control: operators and control laws, the middle layer.

:mod:`.ops` (fractional operators, RBF networks, the Eq. 15 inversion, the compiler
switch), :mod:`.laws` (LQR and FOPID of Section 6, RBF-ADFOBC of Sections 3-4),
:mod:`.contract` (controller protocols and registry), :mod:`.params` (Table 1, the
nominal model), :mod:`.config` (config helpers).  It imports only ``fo_quad_msgs``;
only :mod:`.ros` (the two controller nodes) imports rclpy.
"""
