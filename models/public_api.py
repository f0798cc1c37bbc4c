"""Each layer's public names, imported when first used.

A layer's ``__init__`` lists what users script in ``__all__`` and where each
name lives; :func:`lazy_names` gives it the module ``__getattr__`` and
``__dir__`` of PEP 562 that import a name's module on first access. So
``from aff.models import load_suite`` imports the sensor suites alone, not
the ice tank's physics engine, and a command loads only what it uses.
"""

import importlib


def lazy_names(package, locations):
    """``(__getattr__, __dir__)`` for a package whose public names live in ``locations``.

    Parameters
    ----------
    package : str
        The package's ``__name__`` (for the error message).
    locations : dict
        Public name -> the module that defines it.
    """
    def __getattr__(name):
        if name not in locations:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(locations[name]), name)

    def __dir__():
        return sorted(locations)

    return __getattr__, __dir__
