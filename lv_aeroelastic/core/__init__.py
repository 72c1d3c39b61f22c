# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The physics core: parameters, flow state, exact solver, analytic formulas, simulation.

numpy (scipy where a formula needs it, numba for the engines' arithmetic: each imported
where it is used, numba only with a vehicle that has engines): a sweep worker or a plain
script imports it without rclpy, mcap or matplotlib. Files and ROS live in
:mod:`lv_aeroelastic.storage` and :mod:`lv_aeroelastic.ros`.
"""

import importlib

# the public names, each loaded from its module when first asked for (PEP 562): importing
# one module of the core (a sweep worker's) does not load all of them
_EXPORTS = {
    'make_parameters': 'params', 'Simulation': 'simulation', 'Output': 'simulation',
    'ExactSolver': 'solver', 'Flight': 'flight', 'vehicle_from_mapping': 'vehicle',
    'run_case': 'case', 'summarize': 'report', 'analysis': 'report',
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """Return a public name of the core, importing its module (PEP 562)."""
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f'.{_EXPORTS[name]}', __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


def __dir__() -> list[str]:
    """List the module's names and its public ones."""
    return sorted(set(globals()) | set(__all__))
