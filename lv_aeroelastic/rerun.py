# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``lv_aeroelastic rerun BAG``: simulate a recording again with what it carries.

    lv_aeroelastic rerun BAG [--csv OUT.csv] [--parquet OUT.parquet] [--out NEW_BAG]

No file of the original run is needed: the parameters, the vehicle file and (offline) the
flight come from the bag (:mod:`.storage.provenance`). An offline recording (``simulate
--out``) is run again with its flight, changes, duration and rate as they were, to the same
bits; a live one (the node's) as ``simulate --flight BAG`` runs it, with the node's
parameters and vehicle file. The printed summary is simulate's.
"""

from __future__ import annotations

import argparse


def add_parser(subparsers):
    """Add the ``rerun`` subcommand to an argparse ``subparsers``; return its parser."""
    p = subparsers.add_parser('rerun', help='simulate a recording again with what it carries '
                              '(parameters, vehicle, flight)',
                              description=__doc__.split('\n\n')[0].strip())
    p.add_argument('bag', help='a bag folder or .mcap file of lv_aeroelastic')
    p.add_argument('--csv', help='write the new run as CSV')
    p.add_argument('--parquet', help='write the new run as Parquet')
    p.add_argument('--out', help='write the new run as a bag folder (it carries the same)')
    p.set_defaults(func=cmd_rerun)
    return p


def cmd_rerun(args) -> int:
    """Run the recording ``args.bag`` again; refuse a bag that carries nothing (exit 2)."""
    from .cli import simulate
    from .errors import ParameterError
    from .storage import provenance
    from .storage.inputs import ANGLE_OF_ATTACK, MACH
    from .storage.outputs import check_outputs
    carried = provenance.read(args.bag)
    try:
        vehicle = carried.vehicle()
    except ParameterError as err:
        raise ParameterError(f'{args.bag}: its vehicle file no longer validates (damaged '
                             f'bag?): {err}') from None
    check_outputs({'--csv': args.csv, '--parquet': args.parquet}, [args.bag], bag=args.out)
    options = argparse.Namespace(flight=None, vehicle=None, params=None, duration=None,
                                 rate=None, csv=args.csv, parquet=args.parquet, out=args.out,
                                 mach_topic=MACH.bag_topic, aoa_topic=ANGLE_OF_ATTACK.bag_topic)
    loaded = (vehicle, carried.vehicle_data, carried.vehicle_source or None)
    if carried.kind == 'offline':
        options.duration, options.rate = carried.duration_s, carried.rate_hz
        return simulate(options, carried.params, loaded, (carried.flight, carried.changes))
    options.flight = str(args.bag)   # live: the recorded inputs, as simulate --flight BAG
    return simulate(options, carried.params, loaded)
