"""The simulated arm: rigid-body dynamics, flexible drives, analog torque and velocity loops,
safety."""
