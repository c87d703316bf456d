"""The robot: the torso model and its robot files (TOML, URDF), loads, margins, Pinocchio dynamics, reach and collision sizes."""
