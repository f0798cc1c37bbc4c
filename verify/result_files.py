"""Writing results so that a file is either complete or absent."""

import contextlib
import json
import math
import os
import tempfile
from pathlib import Path

import tomli_w

from aff.models.config import parse_file
from aff.models.errors import ConfigError, NonFiniteResultError


def prepare_folder(path):
    """Create the output folder ``path`` if needed; refuse one that cannot be.

    Raises
    ------
    ConfigError
        If ``path`` is an existing file or cannot be created.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f"{path}: cannot create the folder ({error.strerror})") from None
    if not os.access(path, os.W_OK):
        raise ConfigError(f"{path}: folder is not writable")
    return path


def _refuse_locked(path):
    """Refuse to replace an existing file that is write-protected: not writable for this
    user, or with no write permission for anyone (which even root is held to here)."""
    if path.is_file() and not (os.access(path, os.W_OK) and path.stat().st_mode & 0o222):
        raise ConfigError(f"{path}: exists and is write-protected; not replaced")


def prepare_output(path, suffix):
    """Check, before any work is done, that a result can be written to ``path``.

    Parameters
    ----------
    path : str or Path
        The file to be written.
    suffix : str or tuple of str
        The suffix its format needs, e.g. ``".png"``, or the suffixes of the
        formats it may be written in.

    Raises
    ------
    ConfigError
        For a wrong suffix, a path that is a folder or an existing file that
        is not writable, or a folder that cannot be created or written.
        Nothing is created: a missing folder is made
        when the result is written (:func:`atomic_path`), so a run refused
        later leaves none behind.
    """
    path = Path(path)
    suffixes = (suffix,) if isinstance(suffix, str) else tuple(suffix)
    if path.suffix.lower() not in suffixes:
        raise ConfigError(f"{path}: expected a {' or '.join(suffixes)} file name (the figure "
                          f"is written in the format its suffix names)")
    if path.is_dir():
        raise ConfigError(f"{path}: is a folder; expected a file name")
    _refuse_locked(path)
    existing = path.parent.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent                  # the folders up to here will be made
    if not existing.is_dir():
        raise ConfigError(f"{existing}: exists and is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(f"{existing}: folder is not writable")
    return path


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    If the body raises, the temporary file is removed and ``path`` is left as
    it was, so a reader never sees a half-written result. A ``path`` that
    cannot be replaced is named (ConfigError), not the temporary file.
    """
    path = Path(path)
    prepare_folder(path.parent)
    _refuse_locked(path)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix,
                                         dir=path.parent)   # a writer may go by the suffix
    os.close(handle)
    try:
        yield temporary
        os.chmod(temporary, 0o644)
        try:
            os.replace(temporary, path)
        except OSError as error:
            raise ConfigError(f"{path}: cannot be written ({error.strerror})") from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)
        raise


def non_finite_entry(document, where=""):
    """The path (``"a.b[2]"``) of the first NaN or infinite number in a JSON-like document,
    or None when every number is finite."""
    if isinstance(document, float):
        return None if math.isfinite(document) else (where or "the result")
    if isinstance(document, dict):
        items = ((f"{where}.{key}" if where else str(key), value)
                 for key, value in document.items())
    elif isinstance(document, (list, tuple)):
        items = ((f"{where}[{index}]", value) for index, value in enumerate(document))
    else:
        return None
    return next((path for path in (non_finite_entry(value, name) for name, value in items)
                 if path is not None), None)


def require_finite(document):
    """Refuse a document holding a NaN or infinite number: a failed result, never a number.

    Raises
    ------
    NonFiniteResultError
        Naming the first such entry (:func:`non_finite_entry`).
    """
    path = non_finite_entry(document)
    if path is not None:
        raise NonFiniteResultError(f"{path}: the result is not a finite number")


def json_text(document):
    """``document`` as indented JSON, once :func:`require_finite` has passed it."""
    require_finite(document)
    return json.dumps(document, indent=2, allow_nan=False)


def write_json(path, document):
    """Write ``document`` as indented JSON to ``path``, atomically (:func:`json_text`)."""
    text = json_text(document) + "\n"
    with atomic_path(path) as temporary:
        Path(temporary).write_text(text, encoding="utf-8")


def write_toml(path, document, comment=""):
    """Write ``document`` as TOML to ``path``, atomically, after ``comment`` lines (``# ...``)."""
    header = "".join(f"# {line}\n" if line else "#\n" for line in comment.splitlines())
    with atomic_path(path) as temporary:
        Path(temporary).write_text(header + tomli_w.dumps(document), encoding="utf-8")


def read_json(path):
    """Parse a JSON file; a missing or malformed file is a :class:`ConfigError`
    (``aff.models.config.parse_file``)."""
    return parse_file(path, "JSON", json.loads)
