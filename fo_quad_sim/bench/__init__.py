"""Benchmarks of the node graph, apart from the product: the graph's real-time factor over
processes and composed (:mod:`~fo_quad_sim.bench.graph`), where each process's CPU goes while
the plant steps (:mod:`~fo_quad_sim.bench.procstat`), the bare rclpy floors
(:mod:`~fo_quad_sim.bench.ros.pingpong`), and a Foxglove WebSocket client for the live view's
cost and tests (:mod:`~fo_quad_sim.bench.foxglove_client`).  ``fo-quad bench-graph`` and
``fo-quad bench`` print what they measure; nothing here is a node or a study.
"""
