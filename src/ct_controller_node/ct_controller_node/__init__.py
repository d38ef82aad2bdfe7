"""The 40 Hz motion controllers: PD, computed torque and Equivalent Computed Torque."""
