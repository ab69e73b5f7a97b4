"""Recorded bags: writing helpers, analysis, CSV export and plots (no rclpy)."""
