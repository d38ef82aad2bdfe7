"""ISO 9283 path metrics: cornering overshoot, path accuracy, L2 and orientation errors."""
