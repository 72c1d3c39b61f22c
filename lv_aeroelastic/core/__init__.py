# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The physics core: parameters, flow state, exact solver, analytic formulas, simulation.

numpy (scipy where a formula needs it, numba for the engines' arithmetic: each imported
where it is used, numba only with a vehicle that has engines): a sweep worker or a plain
script imports it without rclpy, mcap or matplotlib. Files and ROS live in
:mod:`lv_aeroelastic.storage` and :mod:`lv_aeroelastic.ros`.
"""

from ..lazy import exports

# the public names, each loaded from its module when first asked for (PEP 562)
__all__, __getattr__, __dir__ = exports(__name__, {
    'make_parameters': 'params', 'Simulation': 'simulation', 'Output': 'simulation',
    'ExactSolver': 'solver', 'Flight': 'flight', 'vehicle_from_mapping': 'vehicle',
    'run_case': 'case', 'summarize': 'report', 'analysis': 'report',
})
