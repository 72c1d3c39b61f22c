# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The thin ROS 2 adapters: ``aeroelastic_node``, ``flight_replay`` and their shared main()."""

__all__ = ['flight_software_example', 'node', 'replay']
