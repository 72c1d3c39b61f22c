# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Output paths checked before anything is written: a refused command changes no file.

A run's CSV, Parquet file or picture is created by truncating its path, so an output that
names one of the command's inputs (``--csv`` the flight itself, ``export BAG --csv`` the bag's
own MCAP file), or another output of the same command, would destroy it; and an output that
cannot be created (its folder missing, a folder in its place) found only after other outputs
were opened would leave those truncated. Both are refused here, up front, in one line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

from ..errors import ParameterError

#: the output path that means standard output (``--csv -``)
STDOUT = '-'
#: the outputs that may be standard output
STDOUT_OPTIONS = ('--csv',)


def is_stdout(path) -> bool:
    """Whether an output path means standard output (``-``)."""
    return path is not None and str(path) == STDOUT


def _files(path: Path) -> list[Path]:
    """Return the files an input stands for: itself, a folder's files, an MCAP's bag."""
    if path.is_dir():
        try:
            return [p for p in path.iterdir() if p.is_file()]
        except OSError:
            return []
    if path.suffix.lower() == '.mcap':
        return [path, path.parent / 'metadata.yaml']   # the bag's metadata, if it has one
    return [path]


def _same(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and a.samefile(b))
    except OSError:
        return False


def check_file_target(path: str | Path, option: str) -> None:
    """Refuse a file output whose folder does not exist or that is a folder (before writing)."""
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f'{option} {path} is a folder; expected a file name')
    parent = path.absolute().parent
    if not parent.is_dir():
        raise ParameterError(f'{option} {path}: folder {parent} does not exist')


def check_outputs(outputs: dict[str, str | Path | None],
                  inputs: Iterable[str | Path | None], bag: str | Path | None = None) -> None:
    """
    Refuse outputs that are an input or each other, and file outputs that cannot be created.

    ``outputs`` maps each file output's option (``--csv``) to its path (None: not given; ``-``:
    standard output, for the options of :data:`STDOUT_OPTIONS` only);
    ``inputs`` are the files or folders read (a folder stands for its own files). A ``bag``
    folder (``--out``; never overwritten: :func:`.bags.unique_bag_path`) is only compared
    with the file outputs.
    """
    for option, p in [*outputs.items(), ('--out', bag)]:
        if p is not None and str(p).strip() == '':   # an unset shell variable, say
            raise ParameterError(f'{option} {str(p)!r} names no file: give a path, or leave the '
                                 'option out')
    for option, p in outputs.items():
        if is_stdout(p) and option not in STDOUT_OPTIONS:
            raise ParameterError(f'{option} -: only --csv writes to standard output; give a '
                                 'file name')
    # standard output is neither an input nor a file to create
    given = {option: Path(p) for option, p in outputs.items() if p and not is_stdout(p)}
    files = dict(given)
    if bag:
        given['--out'] = Path(bag)
    read = [f for p in inputs if p for f in _files(Path(p))]
    for option, path in files.items():
        for source in read:
            if _same(path, source):
                raise ParameterError(f'{option} {path} is an input of this command ({source}); '
                                     'give another file name')
    names = list(given.items())
    for i, (option, path) in enumerate(names):
        for other, other_path in names[i + 1:]:
            if _same(path, other_path):
                raise ParameterError(f'{option} and {other} name the same file {path}')
    for option, path in files.items():
        check_file_target(path, option)
