# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Storage beside the core: parameter and vehicle files, flights, bags, run files.

Imports point one way: storage uses :mod:`lv_aeroelastic.core`, never the ROS adapters.
"""

import importlib

# the public names, each loaded from its module when first asked for (PEP 562)
_EXPORTS = {
    'load_params_file': 'config', 'load_vehicle': 'config', 'load_vehicle_file': 'config',
    'read_flight': 'flights', 'read_run': 'run_stream',
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """Return a public name of storage, importing its module (PEP 562)."""
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f'.{_EXPORTS[name]}', __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


def __dir__() -> list[str]:
    """List the module's names and its public ones."""
    return sorted(set(globals()) | set(__all__))
