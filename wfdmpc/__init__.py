"""wfdmpc: distributed model-predictive control of wind farms (power tracking, fatigue loads)."""

__version__ = "0.1.0"
