# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The Dask engine of a sweep: chunks on a ``dask scheduler`` / ``dask worker`` cluster.

The address is checked before anything is contacted (a malformed one is one line at once);
"connecting to ..." is printed before the connection attempt, which gives up after
``connect_timeout_s``; a cluster on which no chunk finishes for ``stall_timeout_s`` (every
worker gone, or hung) stops the sweep with one line, the finished chunks kept (the caller
merges them; ``--resume`` finishes the rest).
"""

from __future__ import annotations

import logging
import sys

from ..errors import LvAeroelasticError, ParameterError

SCHEMES = ('tcp', 'tls', 'ws', 'wss', 'ucx')
CONNECT_TIMEOUT_S = 20.0
STALL_TIMEOUT_S = 600.0
POLL_S = 0.1
RESULT_TIMEOUT_S = 10.0


class SweepStopped(LvAeroelasticError):
    """The engine cannot go on (a stalled Dask cluster); the finished chunks are kept."""


def check_address(address: str) -> str:
    """Return a Dask scheduler address (``[SCHEME://]HOST:PORT``), or refuse it in one line."""
    try:
        from distributed.comm.addressing import parse_address, parse_host_port
    except ImportError as err:
        raise ParameterError(f'--scheduler needs dask.distributed: {err}') from None
    text = str(address).strip()
    try:
        scheme, location = parse_address(text)
        host, port = parse_host_port(location)
    except (ValueError, TypeError) as err:
        raise ParameterError(f'--scheduler {address!r} is not an address [tcp://]HOST:PORT '
                             f'({err})') from None
    if scheme not in SCHEMES:
        raise ParameterError(f'--scheduler {address!r}: the scheme {scheme!r} is not one of '
                             f'{", ".join(SCHEMES)} (a Dask scheduler, tcp://HOST:8786)')
    if not host or not 0 < int(port) < 65536:
        raise ParameterError(f'--scheduler {address!r} needs a host and a port in 1-65535')
    return text


def run_on_cluster(tasks, address: str, task, take,
                   stall_timeout_s: float = STALL_TIMEOUT_S, say=None,
                   connect_timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """
    Run ``task(*args)`` for every args of ``tasks`` on the cluster; ``take`` each result.

    The scheduler at ``address`` must answer within ``connect_timeout_s`` (Dask retries
    until then); no chunk finishing for ``stall_timeout_s`` raises :class:`SweepStopped`.
    ``say`` prints a line of progress (default: to stderr).
    """
    try:
        from dask.distributed import Client
    except ImportError as err:
        raise ParameterError(f'--scheduler needs dask.distributed: {err}') from None
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    address = check_address(address)
    # A result() that times out (its data went with a dead worker) leaves the client's internal
    # gather tasks to end in AllExit, which asyncio reports as "Task exception was never
    # retrieved" with a traceback; the sweep has already handled it, so that is noise.
    logging.getLogger('asyncio').setLevel(logging.CRITICAL)
    say(f'sweep: connecting to the Dask scheduler at {address} '
        f'(up to {connect_timeout_s:g} s) ...')
    try:
        client = Client(address, timeout=f'{connect_timeout_s}s', set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise ParameterError(f'--scheduler {address}: cannot connect in '
                             f'{connect_timeout_s:g} s: {err}') from None
    futures = []
    try:
        futures = [client.submit(task, *args, pure=False) for args in tasks]
        _collect(client, futures, take, stall_timeout_s, say)
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
        client.close(timeout=10)


def _collect(client, futures, take, stall_timeout_s: float, say) -> None:
    """Take results as they finish; stop when none has finished for ``stall_timeout_s``."""
    import time
    from distributed import KilledWorker
    pending = set(futures)
    last = time.monotonic()
    warned = False
    while pending:
        # a poll of the futures' own state, not distributed.wait(timeout=...): a wait that
        # times out leaves a task whose AllExit nobody retrieves, and asyncio prints its
        # traceback when the process ends
        done = [f for f in pending if f.done()]
        if not done:
            time.sleep(POLL_S)
        taken = 0
        for future in (f for f in done if f in pending):
            # no longer than the stall clock has left: the stall is reported when it is due
            left = stall_timeout_s - (time.monotonic() - last)
            try:
                result = future.result(timeout=min(RESULT_TIMEOUT_S, max(left, POLL_S)))
            except TimeoutError:
                # its result went with a worker that died: Dask computes it again, so it
                # stays pending (result() would otherwise wait for a worker forever)
                continue
            except KilledWorker as err:
                raise SweepStopped(f'the Dask cluster lost the workers of a chunk again and '
                                   f'again ({err})') from None
            pending.discard(future)
            take(result)
            future.release()
            taken += 1
        now = time.monotonic()
        if taken:
            last, warned = now, False
            continue
        workers = len(client.scheduler_info(n_workers=-1).get('workers', {})) \
            if not client.status == 'closed' else 0
        if workers == 0 and not warned:
            say(f'sweep: the Dask cluster has no workers; waiting up to '
                f'{stall_timeout_s:g} s for one')
            warned = True
        if now - last > stall_timeout_s:
            what = 'no workers' if workers == 0 else f'{workers} workers'
            raise SweepStopped(f'the Dask cluster ({what}) finished no chunk in '
                               f'{stall_timeout_s:g} s; {len(pending)} chunks not run')
