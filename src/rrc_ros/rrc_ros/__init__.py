"""The rclpy helpers every rrcsim node shares: process start and shutdown, executors, QoS profiles,
parameter tables, message conversions, real-time scheduling."""
