# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""ament_python build of lv_aeroelastic."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'lv_aeroelastic'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml') + glob('config/*.json')),
        ('share/' + PACKAGE + '/config/flights', glob('config/flights/*.csv')),
        ('share/' + PACKAGE + '/config/vehicles', glob('config/vehicles/*.yaml')),
        ('share/' + PACKAGE + '/config/sweeps', glob('config/sweeps/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='lv_aeroelastic maintainers',
    maintainer_email='maintainers@users.noreply.lvaeroelastic.example',
    description='Launch vehicle bending mode coupled with transonic flow-state alternations',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'lv_aeroelastic = lv_aeroelastic.cli:main',
            'aeroelastic_node = lv_aeroelastic.ros.node:main',
            'flight_replay = lv_aeroelastic.ros.replay:main',
            'flight_software_example = lv_aeroelastic.ros.flight_software_example:main',
        ],
    },
)
