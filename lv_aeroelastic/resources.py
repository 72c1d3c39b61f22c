# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Where the shipped configuration lives: the source tree, or the ament share folder."""

from __future__ import annotations

from pathlib import Path

PACKAGE = 'lv_aeroelastic'


def config_dir() -> Path:
    """Return the ``config`` folder: in a checkout beside the package, else the share folder."""
    local = Path(__file__).resolve().parent.parent / 'config'
    if local.is_dir():
        return local
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE)) / 'config'
    except (ImportError, LookupError, ValueError):
        return local
