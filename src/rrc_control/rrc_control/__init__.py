"""Drive and torque-loop theory (transfer functions, pole placement, RST designs), controller
gains, the control schemes and the test cases, as plain data; no ROS."""
