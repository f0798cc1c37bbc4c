"""The workbench's errors: one hierarchy, so that a caller can tell bad input from a failed result.

Every error the library raises on purpose is an :class:`AffError`. Two kinds:

- *refusals of the input* (exit status 2 on the command line): the input is
  malformed or absurd (:class:`ConfigError`), a sensor layout cannot resolve
  the acceleration (:class:`GeometryError`), a valid design cannot do what it
  is asked (:class:`DesignError`: a filter too fast for the sample time, an
  nPID design asked for an LMI certificate), an export cannot be written
  (:class:`ExportError`);
- *failures of a result* (exit status 1): no certificate
  (:class:`CertificationError`), a simulation that left its envelope
  (:class:`SimulationError`), a compiler that refused the generated code
  (:class:`BuildError`), a placement the optimiser could not find
  (:class:`PlacementError`), a result that came out NaN or infinite
  (:class:`NonFiniteResultError`: never printed as a number).

Each refines the builtin it stands for (``ValueError`` or ``RuntimeError``),
so code written against the builtins keeps working. The classes live in the
models layer, the foundation every layer imports, so that one module names
them all; ``exit_status`` is what ``aff`` returns for each.
"""


class AffError(Exception):
    """Base of every error the workbench raises on purpose."""

    exit_status = 1
    verdict = "failed"


class InputError(AffError, ValueError):
    """The input cannot be used: the command line says ``aff: error: ...`` and exits with 2."""

    exit_status = 2
    verdict = "error"


class ConfigError(InputError):
    """A file, field or option is malformed or out of its range; the message names it."""


class GeometryError(InputError):
    """An accelerometer layout that cannot resolve z = (a_co, alpha, omega_bar): rank G < 12."""


class DesignError(InputError):
    """A valid design that cannot do what is asked of it (the message says why)."""


class ExportError(InputError):
    """A design or target folder that cannot be exported to."""


class CertificationError(AffError, RuntimeError):
    """No certificate: the LMIs are infeasible, or no solver reported an optimal solution."""


class SimulationError(AffError, RuntimeError):
    """A closed-loop run that cannot go on (the state left the model's envelope)."""


class BuildError(AffError, RuntimeError):
    """The generated code did not compile, or its self test failed."""


class PlacementError(AffError, RuntimeError):
    """The placement optimiser found no feasible layout."""


class NonFiniteResultError(AffError, ArithmeticError):
    """A result that came out NaN or infinite; the message names the quantity."""
