"""The optional dependencies (pyproject.toml's extras): a module of one, or the install hint."""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import CtrsimError


def require(module: str, extra: str, purpose: str) -> ModuleType:
    """The imported module, or a CtrsimError saying that purpose needs extra and how to
    install it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise CtrsimError(f'{purpose} needs the {extra} extra: pip install "ctrsim[{extra}]"'
                          ) from None  # fmt: skip
