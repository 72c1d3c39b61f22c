# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
What a recording carries of what made it: parameters, vehicle file, flight.

A bag of lv_aeroelastic (the node's or ``simulate --out``'s) holds, right after its MCAP
header and before any message (so a recording cut short by SIGKILL still has them, and
``repair`` copies them), MCAP Metadata records and Attachments:

* Metadata ``lv_aeroelastic.run``: ``kind`` (``offline`` or ``live``), the package version,
  the flight's source (a file path, ``default``, ``topics`` or ``none``), the vehicle file's
  path, and for an offline run its ``duration_s`` and ``rate_hz`` (as ``repr`` text: the
  same doubles when read back), the flight's origin (ns) and whether it ran in the regime
  throughout;
* Metadata ``lv_aeroelastic.parameters``: every parameter of
  :data:`~lv_aeroelastic.core.params.SPECS` as JSON text;
* Attachment ``vehicle.yaml``: the vehicle file's bytes as read when the run started;
* Attachment ``flight.npz`` (offline): the flight's arrays as run (times, Mach, angle of
  attack in rad, gimbal commands, their times and stamps), bit for bit;
* Attachment ``changes.json`` (offline, a flight that was a bag): the recorded changes and
  faults replayed at their times.

Each attachment's SHA-256 is in the ``run`` record, so a damaged or edited one is refused.
A live recording's flight is the bag's own input topics (``simulate --flight BAG``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
from pathlib import Path

import numpy as np

from ..errors import ParameterError, RecordingError

RUN = 'lv_aeroelastic.run'
PARAMETERS = 'lv_aeroelastic.parameters'
VEHICLE = 'vehicle.yaml'
FLIGHT = 'flight.npz'
CHANGES = 'changes.json'
MEDIA_TYPES = {VEHICLE: 'application/yaml', FLIGHT: 'application/x-npz',
               CHANGES: 'application/json'}


class NothingCarried(RecordingError):
    """A bag without what made it: an older recording, or another tool's bag."""


@dataclasses.dataclass
class Carried:
    """What a run is made of, as a bag carries it (see the module docstring)."""

    kind: str                         # offline | live
    params: object                    # core.params.Parameters
    vehicle_data: bytes | None = None
    vehicle_source: str = ''
    flight: object = None             # core.flight.Flight (offline), None: none or topics
    flight_source: str = 'none'
    changes: list | None = None
    duration_s: float | None = None
    rate_hz: float | None = None
    version: str = ''

    def vehicle(self):
        """Return the carried vehicle, validated (ParameterError), or None."""
        if self.vehicle_data is None:
            return None
        from .config import load_vehicle
        return load_vehicle(self.vehicle_source or VEHICLE, self.vehicle_data)

    def differing(self) -> dict:
        """Return the parameters that differ from their defaults: {name: value}."""
        from ..core.params import SPECS
        out = {}
        for spec in SPECS:
            value = getattr(self.params, spec.name)
            if value != spec.default:
                out[spec.name] = list(value) if isinstance(value, tuple) else value
        return out


def offline(params, vehicle_data: bytes | None, vehicle_source: str | None, flight,
            flight_source: str | None, changes, duration_s: float, rate_hz: float) -> Carried:
    """Return what an offline run (``simulate``) carries."""
    from .. import __version__
    return Carried('offline', params, vehicle_data, str(vehicle_source or ''), flight,
                   str(flight_source) if flight is not None else 'none',
                   None if changes is None else list(changes), float(duration_s),
                   float(rate_hz), __version__)


def live(params, vehicle_data: bytes | None) -> Carried:
    """Return what a node's recording carries (its flight: the recorded input topics)."""
    from .. import __version__
    source = {'': 'topics', 'none': 'none'}.get(params.flight, params.flight)
    return Carried('live', params, vehicle_data, params.vehicle, None, source,
                   version=__version__)


# writing ----------------------------------------------------------------------------------------
def _flight_npz(flight) -> bytes:
    arrays = {'time_s': flight.time_s, 'mach': flight.mach, 'aoa_rad': flight.aoa_rad,
              'engines': np.array(list(flight.commands), dtype=str)}
    for k, values in enumerate(flight.commands.values()):
        arrays[f'command_{k}'] = values
    if flight.command_time_s is not None:
        arrays['command_time_s'] = flight.command_time_s
    if flight.command_stamp_ns is not None:
        arrays['command_stamp_ns'] = flight.command_stamp_ns
    stream = io.BytesIO()
    np.savez_compressed(stream, **arrays)
    return stream.getvalue()


def attachments(carried: Carried) -> dict[str, bytes]:
    """Return the attachments of ``carried``: {name: bytes}."""
    out = {}
    if carried.vehicle_data is not None:
        out[VEHICLE] = bytes(carried.vehicle_data)
    if carried.flight is not None:
        out[FLIGHT] = _flight_npz(carried.flight)
    if carried.changes is not None:
        out[CHANGES] = json.dumps([[t, changed] for t, changed in carried.changes]).encode()
    return out


def records(carried: Carried) -> tuple[dict[str, dict], dict[str, bytes]]:
    """Return ({metadata name: string map}, {attachment name: bytes}) of ``carried``."""
    files = attachments(carried)
    run = {'kind': carried.kind, 'version': carried.version,
           'flight_source': carried.flight_source, 'vehicle_source': carried.vehicle_source}
    if carried.duration_s is not None:
        run.update(duration_s=repr(carried.duration_s), rate_hz=repr(carried.rate_hz))
    if carried.flight is not None:
        run.update(flight_origin_ns=str(int(carried.flight.origin_ns)),
                   flight_always_active=json.dumps(bool(carried.flight.always_active)))
    run.update({f'sha256:{name}': hashlib.sha256(data).hexdigest()
                for name, data in files.items()})
    parameters = {name: json.dumps(list(v) if isinstance(v, tuple) else v)
                  for name, v in dataclasses.asdict(carried.params).items()}
    return {RUN: run, PARAMETERS: parameters}, files


def write(carried: Carried | None, writer) -> None:
    """Write ``carried`` into a just-opened :class:`~.bags.BagWriter` (nothing for None)."""
    if carried is None:
        return
    metadata, files = records(carried)
    for name, data in metadata.items():
        writer.add_metadata(name, data)
    for name, data in files.items():
        writer.add_attachment(name, MEDIA_TYPES[name], data)


# reading ----------------------------------------------------------------------------------------
def read(path: str | Path) -> Carried:
    """
    Return what the bag at ``path`` carries; RecordingError if nothing or damaged.

    A bag that carries nothing (an older recording, another tool's) and a damaged one (an
    attachment whose SHA-256 is not the recorded one, parameters that do not validate) are
    each refused in one line.
    """
    from mcap.records import Attachment
    from .bags import bag_files, check_magic, head_records
    _, mcap_file = bag_files(path)
    try:
        check_magic(mcap_file)
    except OSError as err:
        raise RecordingError(f'cannot read {mcap_file}: {err.strerror}') from None
    heads = head_records(mcap_file)
    metadata = {r.name: dict(r.metadata) for r in heads if not isinstance(r, Attachment)}
    files = {r.name: bytes(r.data) for r in heads if isinstance(r, Attachment)}
    run = metadata.get(RUN)
    if run is None or PARAMETERS not in metadata:
        raise NothingCarried(f'{path} carries no parameters or vehicle of the run that made '
                             'it (an older recording, or not one of lv_aeroelastic): give '
                             'them to simulate --flight instead')
    for name in [k[len('sha256:'):] for k in run if k.startswith('sha256:')]:
        if name not in files:
            raise RecordingError(f'{path}: its attachment {name} is missing (damaged bag)')
        if hashlib.sha256(files[name]).hexdigest() != run[f'sha256:{name}']:
            raise RecordingError(f'{path}: its attachment {name} is not the one recorded '
                                 '(damaged or edited bag); refused')
    try:
        return _carried(run, metadata[PARAMETERS], files)
    except (ParameterError, ValueError, KeyError, TypeError) as err:
        raise RecordingError(f'{path}: what it carries does not read back (damaged bag?): '
                             f'{err}') from None


def _carried(run: dict, parameters: dict, files: dict) -> Carried:
    from ..core.params import make_parameters
    params = make_parameters({k: json.loads(v) for k, v in parameters.items()})
    flight = None
    if FLIGHT in files:
        flight = _flight(files[FLIGHT], run)
    changes = None
    if CHANGES in files:
        changes = [(float(t), dict(changed)) for t, changed in json.loads(files[CHANGES])]
    duration = float(run['duration_s']) if 'duration_s' in run else None
    rate = float(run['rate_hz']) if 'rate_hz' in run else None
    if run.get('kind') not in ('offline', 'live'):
        raise ValueError(f'kind {run.get("kind")!r} is neither offline nor live')
    return Carried(run['kind'], params, files.get(VEHICLE), run.get('vehicle_source', ''),
                   flight, run.get('flight_source', 'none'), changes, duration, rate,
                   run.get('version', ''))


def _flight(data: bytes, run: dict):
    from ..core.flight import Flight
    with np.load(io.BytesIO(data), allow_pickle=False) as arrays:
        engines = [str(e) for e in arrays['engines']]
        return Flight(arrays['time_s'], arrays['mach'], arrays['aoa_rad'],
                      origin_ns=int(run['flight_origin_ns']), source=run['flight_source'],
                      commands={e: arrays[f'command_{k}'] for k, e in enumerate(engines)},
                      command_time_s=arrays['command_time_s'] if 'command_time_s' in arrays
                      else None,
                      command_stamp_ns=arrays['command_stamp_ns'] if 'command_stamp_ns'
                      in arrays else None,
                      always_active=json.loads(run['flight_always_active']))


def describe(path: str | Path) -> dict | None:
    """Return what ``info`` shows of what a bag carries; None when it carries nothing."""
    try:
        carried = read(path)
    except NothingCarried:
        return None
    except RecordingError as err:
        return {'error': str(err)}
    out = {'kind': carried.kind, 'version': carried.version,
           'parameters_not_default': carried.differing(),
           'flight': {'source': carried.flight_source}}
    if carried.flight is not None:
        f = carried.flight
        out['flight'].update(samples=int(f.time_s.size), duration_s=f.duration,
                             engines_commanded=list(f.commands))
    if carried.duration_s is not None:
        out.update(duration_s=carried.duration_s, rate_hz=carried.rate_hz)
    if carried.changes is not None:
        out['changes'] = len(carried.changes)
    try:
        vehicle = carried.vehicle()
    except ParameterError as err:
        out['vehicle'] = {'source': carried.vehicle_source, 'error': str(err)}
        return out
    if vehicle is not None:
        out['vehicle'] = describe_vehicle(vehicle, carried.vehicle_source)
    return out


def describe_vehicle(vehicle, source: str) -> dict:
    """Return a vehicle's modes, sensors and engines, as ``info`` lists them."""
    return {
        'source': source,
        'fairing_station': vehicle.fairing_station,
        'modes': [{'name': m.name, 'frequency_hz': m.frequency_hz,
                   'damping_ratio': m.damping_ratio,
                   'generalized_mass_kg': m.generalized_mass_kg} for m in vehicle.modes],
        'sensors': [{'name': s.name, 'plane': s.plane, 'rate_hz': s.rate_hz}
                    for s in vehicle.sensors],
        'engines': [{'name': e.name, 'station': e.station, 'thrust_n': e.thrust_n}
                    for e in vehicle.engines],
        'buffet': vehicle.buffet is not None,
    }
