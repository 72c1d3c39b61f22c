# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A sweep's folder on disk: finished chunks that survive any stop, resume, overwrite.

Layout of ``DIR``::

    sweep.json          what marks a sweep folder (its kind, written when the sweep makes the
                        folder) and the hash of the resolved spec (resume)
    spec.yaml           the resolved spec (results.write_spec)
    spec_commands.parquet   its commands table, when too large to be inline
    parts/part-SSSSSSSSSSSS-EEEEEEEEEEEE.parquet   one complete Parquet file per finished chunk
    cases.parquet       the parts merged, sorted by case (written at the end, atomically)
    summary.json, sweep.png

A part is written to a temporary name, fsync'ed and renamed, so a part either is complete or
does not exist: SIGKILL or a power cut loses at most the chunks being computed. At the end
(also after SIGINT or SIGTERM) the parts are merged into ``cases.parquet`` (a temporary file
renamed over it). A finished sweep then drops its parts; an interrupted one keeps them, and
``sweep SPEC --out DIR --resume`` runs only the chunks without a part. :func:`read_table`
reads a finished folder (``cases.parquet``) and an unfinished one (its parts) alike.

Only the files named here are ever written or removed: ``--overwrite`` removes exactly these,
and a folder that holds anything else and no ``sweep.json`` is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
import re

from ..errors import ParameterError

MARKER_FILE = 'sweep.json'
PARTS_DIR = 'parts'
CASES_FILE = 'cases.parquet'
COMMANDS_FILE = 'spec_commands.parquet'   # a spec's large commands table (results.py)
# every file a sweep writes in its folder (results.py's names; sweep.png from plot.py)
SWEEP_FILES = (MARKER_FILE, 'spec.yaml', COMMANDS_FILE, CASES_FILE, 'summary.json',
               'sweep.png')
FORMAT = 1
_PART = re.compile(r'^part-(\d{12})-(\d{12})\.parquet$')
_TEMP = re.compile(r'^\..+\.tmp$')


def spec_hash(resolved: dict) -> str:
    """
    SHA-256 of what defines the cases in a resolved spec.

    Two specs with the same hash define the same cases: the inline parameters, vehicle,
    flight, dispersions, seed, number of cases and chunk size are all in it; where the files
    came from (``base.from``) and what only the summary uses (``levels``, ``plot``) are not,
    so a resumed sweep may change its levels.
    """
    data = {k: v for k, v in resolved.items() if k not in ('levels', 'plot')}
    base = dict(data.get('base') or {})
    base.pop('from', None)
    data['base'] = base
    text = json.dumps(data, sort_keys=True, default=repr, separators=(',', ':'))
    return hashlib.sha256(text.encode()).hexdigest()


def part_name(start: int, stop: int) -> str:
    """File name of the part that holds cases start .. stop - 1."""
    return f'part-{start:012d}-{stop:012d}.parquet'


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(str(path), os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems cannot sync a directory; the rename is still atomic
    finally:
        os.close(fd)


def write_atomic(path: Path, write) -> Path:
    """Call ``write(temp_path)``, fsync the result and rename it to ``path``."""
    temp = path.with_name(f'.{path.name}.tmp')
    try:
        write(temp)
        with open(temp, 'rb+') as handle:
            os.fsync(handle.fileno())
        os.replace(temp, path)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)
    return path


MARKER_KIND = 'lv_aeroelastic sweep'   # what the marker says it is
_SHA256 = re.compile(r'^[0-9a-f]{64}$')


def is_sweep_folder(folder: Path) -> bool:
    """
    Whether ``folder`` holds a sweep: its marker, written by the sweep that made the folder.

    Recognised by what the marker holds, not by file names: a user's own ``sweep.json``,
    ``spec.yaml`` or ``summary.json`` does not make a folder a sweep (``--overwrite`` would
    remove them). A marker of a sweep of an earlier version (no ``kind``) still counts when it
    holds this format's keys: the format number and a SHA-256 of the spec.
    """
    try:
        with open(folder / MARKER_FILE, 'rb') as stream:
            marker = json.loads(stream.read(1 << 16))
    except (OSError, ValueError):
        return False
    if not isinstance(marker, dict):
        return False
    if marker.get('kind') == MARKER_KIND:
        return True
    return (marker.get('format') == FORMAT and isinstance(marker.get('spec_sha256'), str)
            and bool(_SHA256.match(marker['spec_sha256']))
            and isinstance(marker.get('complete'), bool) and 'kind' not in marker)


def check_inputs_outside(folder: Path, inputs) -> None:
    """
    Refuse inputs that lie among the files ``--overwrite`` would remove from ``folder``.

    ``sweep DIR/spec.yaml --out DIR --overwrite`` would remove (then rewrite) its own spec;
    the same for a params file, vehicle file or commands CSV kept in ``DIR`` under a name a
    sweep writes, or in its parts folder. Checked before anything is changed.
    """
    targets = [(folder / name).resolve() for name in SWEEP_FILES]
    parts = (folder / PARTS_DIR).resolve()
    for given in inputs:
        if not given:
            continue
        path = Path(given).resolve()
        if path in targets or parts in path.parents:
            raise ParameterError(f'{given} is an input of this sweep, and --overwrite would '
                                 f'remove it from {folder}: copy it elsewhere first (nothing '
                                 'was changed)')


class SweepFolder:
    """The results folder of one sweep: its guard, its parts and the merge at the end."""

    def __init__(self, folder: str | Path):
        if str(folder).strip() == '':
            raise ParameterError("--out '' names no folder: give the sweep's results folder")
        self.path = Path(folder)
        self.parts_dir = self.path / PARTS_DIR

    # the guard ------------------------------------------------------------------------------
    def prepare(self, digest: str, resume: bool = False, overwrite: bool = False) -> None:
        """
        Make the folder ready for a sweep of spec hash ``digest``; refuse what would lose data.

        A new or empty folder is used as is. A sweep folder needs ``resume`` (same spec: its
        parts are kept) or ``overwrite`` (its sweep files are removed, nothing else). Any other
        folder that holds files is refused. Nothing is changed when the call refuses.
        """
        if resume and overwrite:
            raise ParameterError('--resume and --overwrite exclude each other')
        path = self.path
        if path.exists() and not path.is_dir():
            raise ParameterError(f'--out {path}: exists and is not a folder')
        if path.is_dir() and any(path.iterdir()):
            if not is_sweep_folder(path):
                raise ParameterError(f'--out {path}: the folder holds other files and no sweep; '
                                     'give a new or empty folder')
            if resume:
                self._check_resumable(digest)
            elif overwrite:
                self.remove_sweep_files()
            else:
                raise ParameterError(f'--out {path} already holds a sweep: --resume finishes it, '
                                     '--overwrite replaces it')
        path.mkdir(parents=True, exist_ok=True)
        if not self.complete:
            self.parts_dir.mkdir(exist_ok=True)
            for temp in self.parts_dir.iterdir():
                if _TEMP.match(temp.name):
                    temp.unlink()  # a part a killed run was writing: its chunk runs again
        if not (path / MARKER_FILE).is_file():
            self._write_marker({'kind': MARKER_KIND, 'format': FORMAT, 'spec_sha256': digest,
                                'complete': False})

    def _write_marker(self, marker: dict) -> None:
        write_atomic(self.path / MARKER_FILE,
                     lambda p: Path(p).write_text(json.dumps(marker, indent=2) + '\n'))

    @property
    def complete(self) -> bool:
        """Whether cases.parquet holds every case (the sweep finished; no parts are needed)."""
        try:
            return json.loads((self.path / MARKER_FILE).read_text()).get('complete') is True
        except (OSError, ValueError, AttributeError):
            return False

    def mark_complete(self) -> None:
        """Record that cases.parquet is whole, then drop the parts it was merged from."""
        marker = json.loads((self.path / MARKER_FILE).read_text())
        self._write_marker({**marker, 'complete': True})
        self.drop_parts()

    def _check_resumable(self, digest: str) -> None:
        try:
            marker = json.loads((self.path / MARKER_FILE).read_text())
        except (OSError, ValueError):
            raise ParameterError(f'--resume: {self.path} has no readable {MARKER_FILE} (a sweep '
                                 'of an older version, or damaged): use --overwrite') from None
        if not isinstance(marker, dict) or marker.get('format') != FORMAT:
            raise ParameterError(f'--resume: {self.path / MARKER_FILE} is not of this version')
        if marker.get('spec_sha256') != digest:
            raise ParameterError(f'--resume: the spec (with --cases, --seed) differs from the one '
                                 f'{self.path} was run with (see its spec.yaml)')

    def remove_sweep_files(self) -> None:
        """Remove exactly the files a sweep writes (and its parts folder if left empty)."""
        for name in SWEEP_FILES:
            (self.path / name).unlink(missing_ok=True)
            (self.path / f'.{name}.tmp').unlink(missing_ok=True)
        if self.parts_dir.is_dir():
            for item in self.parts_dir.iterdir():
                if _PART.match(item.name) or _TEMP.match(item.name):
                    item.unlink()
            try:
                self.parts_dir.rmdir()
            except OSError:
                pass  # it holds files the sweep did not write: they stay

    # parts ----------------------------------------------------------------------------------
    def done(self, check: bool = False) -> dict[int, int]:
        """
        Return start: stop of every complete part.

        With ``check``, only the parts whose Parquet footer reads and holds their stop - start
        rows: a part damaged after it was written (a copy cut short, a disk error; a run's own
        parts are whole or absent) then counts as not done, and ``--resume`` runs its chunk
        again, replacing it, instead of failing at the merge after every other chunk.
        """
        out = {}
        if self.parts_dir.is_dir():
            for item in self.parts_dir.iterdir():
                match = _PART.match(item.name)
                if match:
                    start, stop = int(match.group(1)), int(match.group(2))
                    if not check or _rows(item) == stop - start:
                        out[start] = stop
        return out

    def write_part(self, start: int, stop: int, table) -> Path:
        """Write the rows of cases start .. stop - 1 as one complete Parquet file."""
        import pyarrow.parquet as pq
        return write_atomic(self.parts_dir / part_name(start, stop),
                            lambda p: pq.write_table(table, str(p), compression='zstd'))

    def merge(self, schema):
        """
        Write ``cases.parquet`` from the parts in case order (atomically); return its table.

        Each part is one row group of the file; the table returned is the one written (the
        summary and the picture need every row, so it is not read back from disk).
        """
        import pyarrow as pa
        import pyarrow.parquet as pq
        tables = []

        def write(temp):
            tables.clear()
            with pq.ParquetWriter(str(temp), schema, compression='zstd') as writer:
                for start, stop in sorted(self.done().items()):
                    table = _read(self.parts_dir / part_name(start, stop))
                    tables.append(table.cast(schema))
                    writer.write_table(tables[-1])
        write_atomic(self.path / CASES_FILE, write)
        return pa.concat_tables(tables) if tables else schema.empty_table()

    def drop_parts(self) -> None:
        """Remove the parts (after a complete merge: cases.parquet holds every row)."""
        for start, stop in self.done().items():
            (self.parts_dir / part_name(start, stop)).unlink(missing_ok=True)
        try:
            self.parts_dir.rmdir()
        except OSError:
            pass


def read_table(folder: str | Path):
    """
    Read the rows of a sweep folder as a pyarrow Table, sorted by case.

    An unfinished folder (parts left: interrupted, killed, or being run) is read from its
    parts, a finished one from ``cases.parquet``.
    """
    import pyarrow as pa
    store = SweepFolder(folder)
    done = sorted(store.done(check=True).items())
    if not done:
        return _read(store.path / CASES_FILE)
    tables = [_read(store.parts_dir / part_name(a, b)) for a, b in done]
    return pa.concat_tables(tables, promote_options='permissive')


def _rows(path: Path) -> int | None:
    """Return the rows of a Parquet file from its footer, or None when it cannot be read."""
    import pyarrow.parquet as pq
    try:
        with pq.ParquetFile(str(path)) as f:
            return f.metadata.num_rows
    except (OSError, ValueError):   # pyarrow's ArrowInvalid is a ValueError
        return None


def _read(path: Path):
    """
    Read one Parquet file whole (``ParquetFile.read``: the same table as ``read_table``).

    ``pyarrow.parquet.read_table`` goes through the datasets layer, which imports pandas
    (0.3 s of a sweep's whole process) for nothing a sweep file holds.
    """
    import pyarrow.parquet as pq
    try:
        with pq.ParquetFile(str(path)) as f:
            return f.read()
    except (OSError, ValueError) as err:   # missing, cut short, not Parquet (ArrowInvalid)
        reason = ' '.join(str(err).split())[:160]
        raise ParameterError(f'{path}: cannot be read ({reason}); --overwrite runs the sweep '
                             'again') from None
