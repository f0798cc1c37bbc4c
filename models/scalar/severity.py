"""The default disturbance profile of increasing severity, as data: its episodes and length.

The signal itself is ``aff.models.scalar.disturbances.increasing_severity``;
this module holds what it is made of without numpy, so that the command line
can describe it in its ``--help`` without loading anything.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class Event:
    """One episode of the default profile."""

    start: float      # onset [s]
    level: float      # change of the mean load [N], reached over `ramp`
    ramp: float       # duration of the raised-cosine ramp to the new level [s], > 0
    amplitude: float  # amplitude of the oscillation that starts with the episode [N]
    frequency: float  # frequency of that oscillation [Hz]


SEVERITY_EVENTS = (
    Event(start=5.0, level=0.5, ramp=4.0, amplitude=0.0, frequency=0.0),
    Event(start=20.0, level=-1.0, ramp=2.0, amplitude=0.05, frequency=0.1),
    Event(start=35.0, level=1.5, ramp=0.5, amplitude=0.1, frequency=0.2),
    Event(start=50.0, level=-2.0, ramp=0.2, amplitude=0.15, frequency=0.4),
)
"""The default episodes: each one a larger, faster load change than the last."""

SEVERITY_DURATION = 65.0
"""Length of the default scenario [s]."""


def describe_profile(events=SEVERITY_EVENTS):
    """One sentence that states the default profile's episodes, for reports and --help."""
    parts = [f"at {e.start:g} s the mean load moves by {e.level:+g} N over a {e.ramp:g} s ramp"
             + (f" and a {e.amplitude:g} N sine at {e.frequency:g} Hz sets in"
                if e.amplitude else "")
             for e in events]
    return "; ".join(parts)
