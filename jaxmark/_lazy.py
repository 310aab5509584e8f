"""Public names imported on first use (PEP 562), for the packages' ``__init__`` modules.

A package lists its public names in a dict name -> defining module and calls
:func:`lazy_exports`; ``from package import name`` and ``package.name`` then import
the defining module only when the name is first asked for, so that importing one
module of a package does not import all of it.
"""

from __future__ import annotations

import importlib
import sys


def lazy_exports(package: str, table: dict[str, str]):
    """``(__getattr__, __dir__)`` for the module ``package`` that re-exports ``table``."""

    def __getattr__(name: str):
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)  # later look-ups skip this function
        return value

    def __dir__():
        return sorted(set(vars(sys.modules[package])) | set(table))

    return __getattr__, __dir__
