"""The message contract of the fo_quad node graph, on standard ROS message types.

This package defines, once, the topic names, message types and QoS profiles of the
graph and the conversions between the core's arrays and ROS messages.  The
node graph (plant, reference, controllers, recorder) is built on it.
"""
