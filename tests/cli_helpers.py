"""Running ``aff`` inside the test process, and the checks every bad input must pass."""

import contextlib
import io
import os
import types

from aff.verify.cli import TRACEBACK_VARIABLE, main


def aff_here(*args):
    """Run ``aff`` in this interpreter (no start-up cost): the exit status and what it printed.

    An exception escaping ``main`` fails the test, so "no traceback" still holds:
    ``AFF_TRACEBACK`` is set, so that ``main``'s last-resort handler lets it through.
    """
    out, err = io.StringIO(), io.StringIO()
    with (contextlib.redirect_stdout(out), contextlib.redirect_stderr(err),
          _traceback_on()):
        code = main([str(arg) for arg in args])
    return types.SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


@contextlib.contextmanager
def _traceback_on():
    previous = os.environ.get(TRACEBACK_VARIABLE)
    os.environ[TRACEBACK_VARIABLE] = "1"
    try:
        yield
    finally:
        if previous is None:
            del os.environ[TRACEBACK_VARIABLE]
        else:
            os.environ[TRACEBACK_VARIABLE] = previous


def assert_bad_input(result, *fragments):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aff: error: "), result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0]
