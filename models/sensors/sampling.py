"""The rate at which the DP sensors are read and the DP computer runs."""

SAMPLE_TIME = 0.02
"""The default sample time h [s] of the DP sensors and computer: 50 Hz, as in Section V."""
