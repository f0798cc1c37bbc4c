"""A progress bar for long runs, on standard error."""

import sys
import time


class ProgressBar:
    """Redrawn in place on a terminal; one line per update when the stream is a file or pipe.

    Parameters
    ----------
    total : int
        Number of units of work.
    what : str
        What a unit is called ("runs").
    stream : file, optional
        Default: standard error.
    width : int
        Characters of the bar.
    """

    def __init__(self, total, what, stream=None, width=30):
        self.total, self.what, self.width = total, what, width
        self.stream = stream or sys.stderr
        self.started = time.perf_counter()
        self.in_place = self.stream.isatty()

    def update(self, done, note=""):
        """Show that ``done`` of ``total`` units are finished; ``note`` names the last one."""
        elapsed = time.perf_counter() - self.started
        filled = self.width * done // max(self.total, 1)
        left = elapsed / done * (self.total - done) if done else float("nan")
        text = (f"[{'#' * filled}{'-' * (self.width - filled)}] {done}/{self.total} "
                f"{self.what}, {elapsed:.0f} s" + (f", about {left:.0f} s left" if done else "")
                + (f" ({note})" if note else ""))
        if self.in_place:
            self.stream.write("\r" + text + "\033[K" + ("\n" if done >= self.total else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


class RunProgress:
    """The fraction done of one long run, as a :class:`ProgressBar` in per cent, shown only once
    the run has taken ``after`` seconds (a short run stays quiet).

    Call it with the fraction done (what ``simulate_design`` reports), and
    :meth:`finish` at the end.
    """

    def __init__(self, what="simulated", after=2.0, stream=None):
        self.what, self.after, self.stream = what, after, stream
        self.started, self.bar = time.perf_counter(), None

    def __call__(self, fraction):
        if self.bar is None and time.perf_counter() - self.started >= self.after:
            self.bar = ProgressBar(100, f"% {self.what}", self.stream)
            self.bar.started = self.started
        if self.bar is not None:
            self.bar.update(int(100 * fraction))

    def finish(self):
        """Show the run complete, if the bar was shown at all."""
        if self.bar is not None:
            self.bar.update(100)
