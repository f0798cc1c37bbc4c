"""Reading user input: TOML files and the checks every field goes through.

Every problem is raised as :class:`ConfigError` with a one-line message that
names the field, what was found and what was expected, so the command line can
print it as it is and exit with status 2.
"""

import csv
import math
import tomllib
from pathlib import Path

import numpy as np

from aff.models.errors import ConfigError


def read_text(path):
    """The UTF-8 text of a file.

    Raises
    ------
    ConfigError
        If the file is missing, unreadable or not UTF-8 text.
    """
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise ConfigError(f"{path}: cannot read ({error.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a UTF-8 text file") from None


def parse_file(path, kind, parse):
    """``parse`` of a file's text; whatever the parser cannot take is a :class:`ConfigError`.

    The reader boundary of every input file: besides a parser's own syntax
    error, an integer of thousands of digits (Python's limit on integer
    strings), nesting too deep for the parser, a CSV cell beyond the csv
    module's field limit, or a size that exhausts memory.

    Parameters
    ----------
    path : str or Path
        The file, named in the message.
    kind : str
        What it should hold ("TOML", "JSON", "CSV").
    parse : callable
        From the file's text to its document.

    Raises
    ------
    ConfigError
        If the file cannot be read or parsed, naming the file and the reason.
    """
    text = read_text(path)
    try:
        return parse(text)
    except RecursionError:
        raise ConfigError(f"{path}: malformed {kind}: nested too deeply") from None
    except MemoryError:
        raise ConfigError(f"{path}: malformed {kind}: too large to hold in memory") from None
    except (ValueError, csv.Error) as error:
        reason = " ".join(str(error).split())
        if "integer string conversion" in reason:
            reason = "an integer of more digits than any quantity needs"
        raise ConfigError(f"{path}: malformed {kind}: {reason}") from None


def load_toml(path):
    """Parse a TOML file into a dict.

    Parameters
    ----------
    path : str or Path
        The file to read.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    ConfigError
        If the file is missing, unreadable or not valid TOML (:func:`parse_file`).
    """
    return parse_file(path, "TOML", tomllib.loads)


def check_keys(table, allowed, where, required=()):
    """Reject unknown and missing keys of a TOML table.

    Parameters
    ----------
    table : dict
        The table as parsed.
    allowed : iterable of str
        The keys this table may hold.
    where : str
        How to name the table in a message, e.g. ``"sensor 2"``.
    required : iterable of str, optional
        The keys it must hold.

    Raises
    ------
    ConfigError
        Naming the first unknown key and the allowed ones, or the first
        missing key.
    """
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected a table, got {type(table).__name__}")
    allowed = list(dict.fromkeys(allowed))          # each named once, in order
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"{where}: unknown key '{key}'; allowed: {', '.join(allowed)}")
    for key in required:
        if key not in table:
            raise ConfigError(f"{where}: missing key '{key}'")


def finite_float(value, where):
    """Return ``value`` as a float, refusing booleans, text, NaN and inf.

    Raises
    ------
    ConfigError
        If ``value`` is not a finite real number.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}: expected a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:
        raise ConfigError(f"{where}: expected a finite number, got an integer too large "
                          "for a float") from None
    if not math.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value}")
    return value


def finite_vector(value, length, where, meaning):
    """Return ``value`` as a tuple of ``length`` finite floats.

    Parameters
    ----------
    value : object
        What the file holds.
    length : int
        The number of entries expected.
    where : str
        The field's name for messages.
    meaning : str
        What the entries are, e.g. ``"x, y, z in m"``.

    Raises
    ------
    ConfigError
        If ``value`` is not a list of ``length`` finite numbers.
    """
    if not isinstance(value, list):
        raise ConfigError(f"{where}: expected a list of {length} numbers ({meaning}), "
                          f"got {value!r}")
    if len(value) != length:
        raise ConfigError(f"{where} has {len(value)} entries; expected {length} ({meaning})")
    return tuple(finite_float(item, f"{where}[{i}]") for i, item in enumerate(value))


def whole_number(value, where, low=0, high=None):
    """``value`` if it is an integer (not a bool) from ``low`` to ``high`` (no bound: None).

    Raises
    ------
    ConfigError
        Naming ``where``, the range and the value.
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < low or (
            high is not None and value > high):
        expected = f">= {low}" if high is None else f"from {low} to {high}"
        raise ConfigError(f"{where}: expected a whole number {expected}, got {value!r}")
    return value


def positive_float(value, where, unit, at_most=None):
    """A finite number > 0, and at most ``at_most`` when given; ``unit`` names its unit."""
    number = finite_float(value, where)
    if number <= 0.0:
        raise ConfigError(f"{where}: expected a value > 0 {unit}, got {number:g}")
    if at_most is not None and number > at_most:
        raise ConfigError(f"{where}: expected at most {at_most:g} {unit}, got {number:g}")
    return number


def bounded_float(value, where, unit, low, high):
    """A finite number from ``low`` to ``high``; ``unit`` names its unit for the message."""
    number = finite_float(value, where)
    if not low <= number <= high:
        raise ConfigError(f"{where}: expected {low:g} to {high:g} {unit}, got {number:g}")
    return number


def entries_at_most(values, where, limit, unit):
    """``values`` if no entry exceeds ``limit`` in magnitude (a plausible range, checked
    before the numbers meet a solver); ``unit`` names their units for the message."""
    largest = float(np.max(np.abs(np.asarray(values, dtype=float))))
    if largest > limit:
        raise ConfigError(f"{where}: an entry of {largest:g} {unit}; expected at most "
                          f"{limit:g} in magnitude")
    return values


def matrix3(value, where):
    """A 3x3 matrix from a list of 3 numbers (its diagonal) or a list of 3 rows.

    Raises
    ------
    ConfigError
        If the shape is wrong or an entry is not a finite number.
    """
    if isinstance(value, list) and value and all(isinstance(row, list) for row in value):
        if len(value) != 3:
            raise ConfigError(f"{where} has {len(value)} rows; expected 3 (a 3x3 matrix)")
        rows = [finite_vector(row, 3, f"{where}[{i}]", "a row of a 3x3 matrix")
                for i, row in enumerate(value)]
        return np.array(rows)
    return np.diag(finite_vector(value, 3, where, "the diagonal of a 3x3 matrix, or 3 rows"))


def symmetric_positive_definite(value, where):
    """A 3x3 symmetric positive definite matrix (see :func:`matrix3` for the forms).

    Raises
    ------
    ConfigError
        If the matrix is not symmetric (to 1e-9 relative) or not positive definite.
    """
    matrix = matrix3(value, where)
    scale = max(np.abs(matrix).max(), np.finfo(float).tiny)
    if np.abs(matrix - matrix.T).max() > 1e-9 * scale:
        raise ConfigError(f"{where}: expected a symmetric matrix, got {matrix.tolist()}")
    smallest = np.linalg.eigvalsh(matrix)[0]
    if smallest <= 0.0:
        raise ConfigError(f"{where}: expected a positive definite matrix; its smallest "
                          f"eigenvalue is {smallest:g}")
    return matrix


def load_named_or_file(spec, folder, what, listing, build, relative_to=None):
    """Load ``spec`` as the name of a shipped TOML file in ``folder``, or as a path.

    Parameters
    ----------
    spec : str or Path
        A shipped name (a file stem in ``folder``) or a file path.
    folder : Path
        Where the shipped files are.
    what, listing : str
        How to call one item and the list of names in messages ("suite", "presets").
    build : callable
        ``build(document, source)`` validates the parsed document.
    relative_to : Path, optional
        The folder a relative path is taken from: that of the file that names
        ``spec`` (a design naming its suite); default the working directory.

    Raises
    ------
    ConfigError
        If ``spec`` is neither, or the document is invalid.
    """
    if not isinstance(spec, (str, Path)):
        raise ConfigError(f"{what}: expected a name or a file path, got {str(spec)[:40]!r}")
    spec = str(spec)
    names = sorted(path.stem for path in Path(folder).glob("*.toml"))
    if spec in names:
        return build(load_toml(Path(folder) / f"{spec}.toml"), spec)
    path = Path(spec)
    if relative_to is not None and not path.is_absolute():
        path = Path(relative_to) / path
    try:
        exists = path.exists()
    except OSError as error:                     # a name longer than the file system takes
        raise ConfigError(f"{what} {spec[:40]!r}...: not a file name ({error.strerror})") from None
    if not exists:
        raise ConfigError(f"{what} '{spec}': no such file, and not a shipped one "
                          f"({listing}: {', '.join(names)})")
    return build(load_toml(path), str(path))
