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
