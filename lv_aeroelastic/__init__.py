# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Launch vehicle bending response coupled with transonic flow-state alternations.

The core (parameters, flow state, exact solver, analytic formulas, flights, recording)
knows nothing of ROS; :mod:`lv_aeroelastic.ros.node` and :mod:`lv_aeroelastic.ros.replay` are the
thin ROS 2 adapters on top.
"""

__version__ = '0.1.0'
