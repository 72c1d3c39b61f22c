# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Copyright and license notice in every source file, as ament_copyright checks.

ament_copyright is not published as a PyPI wheel, so this test applies its rule (a
copyright line and a known license in the header of each file) with the same scope.
"""

from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parent.parent
HEADER = re.compile(r'^# Copyright (\d{4}) .+\n# SPDX-License-Identifier: Apache-2\.0$', re.M)


def sources():
    for folder in ('lv_aeroelastic', 'test', 'tools'):
        yield from sorted((ROOT / folder).rglob('*.py'))
    yield ROOT / 'setup.py'


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    missing = [str(p.relative_to(ROOT)) for p in sources()
               if not HEADER.search('\n'.join(p.read_text().splitlines()[:5]))]
    assert not missing, 'no copyright/license header: ' + ', '.join(missing)
    license_file = ROOT / 'LICENSE'
    assert 'Apache License' in license_file.read_text()
