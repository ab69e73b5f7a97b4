"""The intra-process bus of a composed graph (fo_quad_msgs.ros.intra): real rclpy nodes, one
executor, and a reader in a second context (its own DDS participant) for the DDS side.
"""

import contextlib
import time

import pytest


def _nodes(ctx, *names):
    from rclpy.node import Node

    from fo_quad_msgs.ros.node import FoQuadNode

    class _Node(FoQuadNode, Node):
        pass

    return [_Node(n, context=ctx) for n in names]


def _odom_bytes(sec: int) -> bytes:
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    m = Odometry()
    m.header.stamp.sec = sec
    m.header.frame_id = "world"
    return serialize_message(m)


@contextlib.contextmanager
def _bus_nodes(*names):
    """A fresh context with an active bus, nodes ``names`` in it and an odometry publisher on
    the first; yields ``(bus, nodes, publisher, executor)``.
    """
    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from fo_quad_msgs.ros.intra import IntraProcessBus
    from fo_quad_msgs.ros.qos import profile

    ctx = Context()
    rclpy.init(context=ctx)
    nodes, ex = [], None
    try:
        with IntraProcessBus(ctx) as bus:
            nodes = _nodes(ctx, *names)
            pub = nodes[0].streams.publisher(Odometry, "odom", profile("control"))
            ex = EventsExecutor(context=ctx)
            yield bus, nodes, pub, ex
    finally:
        release_context(ctx, ex, nodes)


def _spin_until(ex, cond, timeout=10.0):
    end = time.monotonic() + timeout
    while not cond() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.05)
    return cond()


@pytest.mark.ros
def test_the_bus_delivers_after_the_callback_in_publish_order(ros_domain):
    from nav_msgs.msg import Odometry
    from rclpy.subscription import Subscription
    from std_msgs.msg import String

    from fo_quad_msgs.ros.intra import BusPublisher, BusSubscription
    from fo_quad_msgs.ros.qos import profile

    with _bus_nodes("bus_a", "bus_b") as (bus, (a, b), pub, ex):
        got, depth = [], [0]

        def cb(tag):
            def f(data):
                depth[0] += 1
                assert depth[0] == 1, "a delivery ran inside another"
                got.append((tag, data))
                if tag == "b" and data == _odom_bytes(1):
                    pub.publish(_odom_bytes(3))   # published from a callback: queued, not nested
                depth[0] -= 1
            return f

        sub_b = b.streams.subscription(Odometry, "odom", cb("b"), profile("control"))
        sub_a = a.streams.subscription(Odometry, "odom", cb("a"), profile("control"))
        # a latched topic, and any endpoint not made through the node's streams, stays a DDS entity
        status = b.create_subscription(String, "status/plant", lambda m: None, profile("latched"))
        assert isinstance(pub, BusPublisher) and isinstance(sub_b, BusSubscription)
        assert isinstance(status, Subscription)
        # rclpy's own methods are the node's, not the bus's: only ``node.streams`` routes
        plain = a.create_publisher(Odometry, "odom", profile("control"))
        assert not isinstance(plain, BusPublisher) and plain.get_subscription_count() == 0
        a.destroy_publisher(plain)
        assert pub.get_subscription_count() == 2 and sub_b.get_publisher_count() == 1
        assert pub.topic_name == "/odom"                     # the DDS publisher's own attributes
        assert a.count_subscribers("/odom") == 0             # no DDS reader: the bus's are not

        ex.add_node(a)
        ex.add_node(b)
        pub.publish(_odom_bytes(1))
        pub.publish(_odom_bytes(2))
        assert got == []                                     # nothing runs inside publish
        assert _spin_until(ex, lambda: len(got) == 6)
        assert got == [("b", _odom_bytes(1)), ("a", _odom_bytes(1)), ("b", _odom_bytes(2)),
                       ("a", _odom_bytes(2)), ("b", _odom_bytes(3)), ("a", _odom_bytes(3))]
        assert bus.delivered == 6

        assert a.streams.destroy(sub_a)
        assert pub.get_subscription_count() == 1
        pub.publish(_odom_bytes(4))
        assert _spin_until(ex, lambda: len(got) == 7)
        ex.spin_once(timeout_sec=0.1)
        assert got[6:] == [("b", _odom_bytes(4))]

        # a callback's exception leaves the executor's spin, as any callback's does
        def boom(data):
            raise ValueError("boom in a bus callback")

        b.streams.subscription(Odometry, "odom", boom, profile("control"))
        pub.publish(_odom_bytes(5))
        with pytest.raises(ValueError, match="boom in a bus callback"):
            _spin_until(ex, lambda: False, timeout=2.0)


@pytest.mark.ros
def test_a_reader_outside_the_process_hears_a_bus_stream(ros_domain):
    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from fo_quad_msgs.ros.intra import IntraProcessBus
    from fo_quad_msgs.ros.qos import profile

    inside, outside = Context(), Context()
    rclpy.init(context=inside)
    rclpy.init(context=outside)
    a = ext = ex_in = ex_out = None
    try:
        with IntraProcessBus(inside):
            (a,) = _nodes(inside, "bus_pub")
            pub = a.streams.publisher(Odometry, "odom", profile("control"))
            ext = Node("outside_reader", context=outside)
            heard = []
            ext.create_subscription(Odometry, "odom", lambda m: heard.append((m.header.stamp.sec, m.header.frame_id)),
                                    profile("control"))
            ex_in, ex_out = SingleThreadedExecutor(context=inside), SingleThreadedExecutor(context=outside)
            ex_in.add_node(a)
            ex_out.add_node(ext)
            end = time.monotonic() + 15
            while pub.get_subscription_count() < 1 and time.monotonic() < end:
                ex_out.spin_once(timeout_sec=0.05)
                ex_in.spin_once(timeout_sec=0.0)
            assert pub.get_subscription_count() == 1                # the DDS reader outside counts
            time.sleep(0.1)   # past the publisher's look at DDS's matched readers
            sec = 0
            while not heard and time.monotonic() < end:
                sec += 1
                pub.publish(_odom_bytes(sec))
                ex_out.spin_once(timeout_sec=0.05)
            assert heard and heard[0][0] >= 1 and heard[0][1] == "world"
    finally:
        release_context(inside, ex_in, [a])
        release_context(outside, ex_out, [ext])


def test_the_bus_serves_lockstep_composed_runs_only():
    from fo_quad_sim.launch.bringup import intra_process_wanted

    assert intra_process_wanted({"plant": {"mode": "lockstep"}}, {})
    assert not intra_process_wanted({"plant": {"mode": "realtime"}}, {})
    assert not intra_process_wanted({"plant": {"mode": "lockstep"}}, {"FO_QUAD_INTRA_PROCESS": "0"})


@pytest.mark.ros
def test_the_executors_timers_keep_their_turn_while_the_bus_runs(ros_domain):
    # A chain that never runs dry (each delivery publishes the next, as lockstep does) must
    # leave the executor to a 20 ms timer, which a zero-period drain timer would starve.
    from nav_msgs.msg import Odometry
    from rclpy.clock import Clock, ClockType

    from fo_quad_msgs.ros.qos import profile

    with _bus_nodes("bus_chain") as (bus, (a,), pub, ex):
        msg = _odom_bytes(1)

        def step(data):
            end = time.perf_counter() + 50e-6    # a step's work
            while time.perf_counter() < end:
                pass
            pub.publish(msg)

        a.streams.subscription(Odometry, "odom", step, profile("control"))
        ticks = []
        a.create_timer(0.02, lambda: ticks.append(time.monotonic()), clock=Clock(clock_type=ClockType.STEADY_TIME))
        ex.add_node(a)
        pub.publish(msg)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:
            ex.spin_once(timeout_sec=0.05)
        gaps = [b - a for a, b in zip(ticks, ticks[1:])]
        assert bus.delivered > 2000                     # the chain ran all along
        assert 80 <= len(ticks) <= 110 and max(gaps) < 0.15, (len(ticks), max(gaps))
