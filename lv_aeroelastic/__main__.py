# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""``python -m lv_aeroelastic``: the offline command line."""

import sys

from .cli import main

sys.exit(main())
