"""Checking trajectories: dense verification (torques, limits, collisions), the trajectory table (CSV), its sidecar and the file check ``torso check``."""
