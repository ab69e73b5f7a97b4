"""The benchmarks that speak rclpy themselves: the ping-pong floors."""
