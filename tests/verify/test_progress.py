"""Progress of long runs: shown after its delay, silent before."""

import io

from aff.verify.progress import RunProgress


def test_a_run_shows_its_progress_once_it_has_taken_long_enough():
    stream = io.StringIO()
    shown = RunProgress(after=0.0, stream=stream)
    for fraction in (0.0, 0.25, 0.5):
        shown(fraction)
    shown.finish()
    lines = stream.getvalue().splitlines()
    assert [line.split("]")[1].split()[0] for line in lines] == ["0/100", "25/100", "50/100",
                                                                  "100/100"]


def test_a_short_run_stays_quiet():
    stream = io.StringIO()
    shown = RunProgress(after=3600.0, stream=stream)
    for fraction in (0.0, 0.5):
        shown(fraction)
    shown.finish()
    assert stream.getvalue() == ""
