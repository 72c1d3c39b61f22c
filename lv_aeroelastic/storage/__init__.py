# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Storage beside the core: parameter and vehicle files, flights, bags, run files.

Imports point one way: storage uses :mod:`lv_aeroelastic.core`, never the ROS adapters.
"""

from ..lazy import exports

# the public names, each loaded from its module when first asked for (PEP 562)
__all__, __getattr__, __dir__ = exports(__name__, {
    'load_params_file': 'config', 'load_vehicle': 'config', 'load_vehicle_file': 'config',
    'read_flight': 'flights', 'read_run': 'run_stream',
})
