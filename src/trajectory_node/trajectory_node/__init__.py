"""The ISO 9283 test path and its inverse kinematics."""
