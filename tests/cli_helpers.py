"""Running ``aff`` inside the test process, and the checks every bad input must pass."""

import contextlib
import io
import types

from aff.verify.cli import main


def aff_here(*args):
    """Run ``aff`` in this interpreter (no start-up cost): the exit status and what it printed.

    An exception escaping ``main`` fails the test, so "no traceback" still holds.
    """
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(arg) for arg in args])
    return types.SimpleNamespace(returncode=code, stdout=out.getvalue(), stderr=err.getvalue())


def assert_bad_input(result, *fragments):
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aff: error: "), result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0]
