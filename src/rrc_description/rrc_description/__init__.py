"""URDF, drive and payload parameters of the RRC K-1607 arm, with validating loaders."""
