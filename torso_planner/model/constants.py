"""Physical constants of the model."""

GRAVITY_M_S2 = 9.81
"""Standard gravity used throughout (the paper's 470 N upper body is 47.9 kg with it)."""
