"""A whole-sample transport delay, as used by sensors and signal processing."""

from collections import deque

from aff.models.config import whole_number


class DelayLine:
    """Delay a sampled signal by a fixed number of samples.

    ``push(x_k)`` returns ``x_{k-n}``; while fewer than ``n`` samples have gone
    in it returns ``initial``, the value the line was filled with. With
    ``n = 0`` it passes each sample straight through.

    Parameters
    ----------
    samples : int
        The delay n [samples], >= 0.
    initial : object
        What the line holds before the first sample arrives.
    """

    def __init__(self, samples, initial):
        self.samples = whole_number(samples, "delay: samples")
        self._queue = deque([initial] * samples)

    def push(self, value):
        """Feed the newest sample in; return the one from ``samples`` steps ago."""
        if self.samples == 0:
            return value
        self._queue.append(value)
        return self._queue.popleft()
