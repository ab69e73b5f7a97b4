"""What every fo_quad node shares on rclpy: QoS profiles, message classes, the node base."""
