"""Export files from templates: package files rendered with the standard library's ``string.Template``.

Each export target keeps its files as templates in ``templates/TARGET/``
beside this module (``templates/c/`` for the C export), and names them in
one list of ``(template, output)`` pairs, the output name a ``str.format``
pattern of the export's ``name``. A template writes ``${field}`` for a
value of the fields its target computes from the manifest, and ``$$``
for a literal ``$`` (Make's ``$$@``, CMake's ``$${VAR}``). A field a
template needs but was not given is an error (``KeyError``), never an
empty string.
"""

from importlib.resources import files
from string import Template


def template_text(target, template):
    """The text of one template of an export target, as the package holds it."""
    return files(__package__).joinpath("templates", target, template).read_text()


def render_templates(target, templates, fields):
    """The files of an export target: {output name: text}.

    Parameters
    ----------
    target : str
        Folder of the target's templates under ``templates/`` ("c").
    templates : sequence of (str, str)
        ``(template, output)`` pairs; ``output`` is formatted with ``name``.
    fields : dict
        The values the templates refer to, including ``name``.

    Returns
    -------
    dict
    """
    return {output.format(name=fields["name"]):
            Template(template_text(target, template)).substitute(fields)
            for template, output in templates}
