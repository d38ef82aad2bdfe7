"""Bags of rrcsim runs (rosbag2 as Jazzy writes it: MCAP, metadata v9): the writer, reading, the
ISO score of a bag alone, recovery and plots; rosbags only, never rclpy."""
