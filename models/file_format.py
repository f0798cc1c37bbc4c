"""The layout of an input file: its tables, and each key's type, unit, default, range and meaning.

Every reader of a TOML file states its format as a :class:`FileFormat` beside
the code that validates it, and asks the format which keys a table may and
must hold (:meth:`FileFormat.allowed`, :meth:`FileFormat.required`), so that
a key is accepted only once it is described. ``aff formats`` prints the
reference of every format (``aff.verify.formats``), and ``docs/input-files.md``
is that reference; a test fails when the two differ. The ranges are written
from the readers' own limits (``MAX_DURATION``, ``NOISE_RANGES``, ...), and
where a key gives ``bounds`` a test checks that the reader refuses a value
beyond them.
"""

from dataclasses import dataclass

REQUIRED = "required"
"""The default of a key the table must hold."""


@dataclass(frozen=True)
class Key:
    """One key of a table.

    Attributes
    ----------
    name : str
    kind : str
        Its TOML type: ``float``, ``int``, ``string``, ``[3 floats]``, ...
    unit : str
        The unit of its value in the file (``-`` for none).
    default : str
        Its value when absent, or ``REQUIRED``.
    allowed : str
        The values the reader accepts.
    meaning : str
        What it sets.
    bounds : tuple
        (low, high): the reader refuses a number below low or above high
        (each entry of a list); empty where the range is not a plain interval.
    """

    name: str
    kind: str
    unit: str
    default: str
    allowed: str
    meaning: str
    bounds: tuple = ()


@dataclass(frozen=True)
class Table:
    """One table of a file: ``""`` for the top level, ``"[noise]"``, ``"[[fault]]"``, ...

    ``variant`` names a table whose keys depend on one of its values (a
    ``[law]`` of one kind); ``meaning`` says what the table holds.
    """

    heading: str
    meaning: str
    keys: tuple
    variant: str = ""

    @property
    def title(self):
        """How the reference names it."""
        heading = self.heading or "top level"
        return f"{heading} ({self.variant})" if self.variant else heading


@dataclass(frozen=True)
class FileFormat:
    """The tables of one kind of input file."""

    kind: str
    summary: str
    tables: tuple

    def table(self, heading, variant=""):
        """The table of this heading (and variant)."""
        for table in self.tables:
            if table.heading == heading and table.variant == variant:
                return table
        raise KeyError(f"{self.kind} has no table {heading!r} {variant!r}")

    def allowed(self, heading, variant=""):
        """The keys the table may hold, in order."""
        return tuple(key.name for key in self.table(heading, variant).keys)

    def required(self, heading, variant=""):
        """The keys the table must hold."""
        return tuple(key.name for key in self.table(heading, variant).keys
                     if key.default == REQUIRED)

    def markdown(self):
        """The reference of this format: a section with a table of keys per TOML table."""
        lines = [f"## {self.kind}", "", self.summary, ""]
        for table in self.tables:
            lines += [f"### `{table.title}`" if table.heading else f"### {table.title}", "",
                      table.meaning, "",
                      f"| {'column' if table.heading == 'columns' else 'key'} | type | unit | "
                      "default | allowed | meaning |",
                      "|---|---|---|---|---|---|"]
            lines += ["| " + " | ".join([f"`{key.name}`"] + [
                _cell(text) for text in (key.kind, key.unit, key.default, key.allowed,
                                         key.meaning)]) + " |" for key in table.keys]
            lines.append("")
        return "\n".join(lines)


def _cell(text):
    """Text as a Markdown table cell: its bars escaped."""
    return text.replace("|", "\\|")
