"""A package's names imported when first used: the module-level ``__getattr__`` and ``__dir__``.

The packages above the core (``analysis``, ``sim``, ``tuning``, ``logs``) re-export the names of
their submodules without importing them, so that importing the package (for one name, or for the
command line's parser) does not load numpy, scipy or a log reader. Each builds its two module
hooks here from its table of name -> submodule (PEP 562).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["exports"]


def exports(
    package: str, table: Mapping[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` for the names of ``table``.

    Parameters
    ----------
    package : str
        The package's name (its ``__name__``).
    table : mapping of str to str
        Each exported name -> the submodule (relative to ``package``) that defines it.
    namespace : dict
        The package's ``globals()``: a name once imported is stored there, so the next access
        does not come back here; ``__dir__`` lists it with the package's ``__all__``.
    """

    def getattr_(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value

    def dir_() -> list[str]:
        return sorted(set(namespace) | set(namespace.get("__all__", ())))

    return getattr_, dir_
