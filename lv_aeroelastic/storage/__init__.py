# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Storage beside the core: parameter and vehicle files, flights, bags, run files.

Imports point one way: storage uses :mod:`lv_aeroelastic.core`, never the ROS adapters.
"""
