"""The headless simulator: one scheme's closed loop tick by tick, lanes (K closed loops in one
process), a scored ISO 9283 run and the test cases' set-up; no ROS."""
