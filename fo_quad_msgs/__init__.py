"""fo_quad_msgs: the contract of the fo_quad node graph, the bottom layer.

Topic names, message types and QoS classes (:mod:`.contract`), the state codec
(:mod:`.codec`), the reference sample (:mod:`.reference`), conversions between the
core's values and ROS messages (:mod:`.convert`), the parameter specs
(:mod:`.params`) and the project's errors (:mod:`.errors`).  Only :mod:`.ros`
imports rclpy; nothing here imports ``fo_quad_control`` or ``fo_quad_sim``.
"""
