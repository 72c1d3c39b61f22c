# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Each subpackage's public names (``__all__``) resolve, loaded when first asked for."""

import importlib
import subprocess
import sys

import pytest

PACKAGES = ('lv_aeroelastic.core', 'lv_aeroelastic.storage', 'lv_aeroelastic.sweep',
            'lv_aeroelastic.ros')


@pytest.mark.parametrize('package', PACKAGES)
def test_every_public_name_resolves(package):
    module = importlib.import_module(package)
    assert module.__all__ == sorted(module.__all__) and module.__all__
    for name in module.__all__:
        value = getattr(module, name, None)
        if value is None:   # a subpackage's module (sweep, ros): importable by its name
            value = importlib.import_module(f'{package}.{name}')
        assert value is not None, name
    with pytest.raises(AttributeError, match='no attribute'):
        module.not_a_public_name  # noqa: B018 - the lookup is the test


def test_one_public_name_loads_its_module_only():
    """`from lv_aeroelastic.core import make_parameters` does not load the simulation."""
    code = ('import sys\n'
            'from lv_aeroelastic.core import make_parameters\n'
            'from lv_aeroelastic.storage import read_flight\n'
            'loaded = [m for m in ("lv_aeroelastic.core.simulation", "lv_aeroelastic.core.solver",'
            ' "lv_aeroelastic.storage.bags") if m in sys.modules]\n'
            'print(make_parameters().frequency_hz, read_flight.__name__, loaded)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60, check=True).stdout.split()
    assert out[1] == 'read_flight' and float(out[0]) > 0.0
    assert 'lv_aeroelastic.core.simulation' not in ' '.join(out[2:]), out
