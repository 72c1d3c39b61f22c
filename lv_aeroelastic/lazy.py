# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""A package's public names, each imported from its module when first asked for (PEP 562)."""

import importlib
import sys
from typing import Callable, Mapping


def exports(module: str, where: Mapping[str, str], package: str | None = None
            ) -> tuple[list[str], Callable, Callable]:
    """
    Return ``(__all__, __getattr__, __dir__)`` for ``module``: ``where`` maps name -> module.

    The modules are named relative to ``package`` (``module`` itself by default: a package's
    ``__init__``), as ``'params'`` or ``'..core.report'``. Importing one name loads its module
    only, so a script (a sweep worker) that needs one loads no more; the value is then kept in
    ``module``'s namespace.
    """
    anchor = package or module

    def __getattr__(name: str):
        source = where.get(name)
        if source is None:
            raise AttributeError(f'module {module!r} has no attribute {name!r}')
        relative = source if source.startswith('.') else '.' + source
        value = getattr(importlib.import_module(relative, anchor), name)
        setattr(sys.modules[module], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[module])) | set(where))
    return sorted(where), __getattr__, __dir__
