# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The ``main()`` shared by the lv_aeroelastic nodes: init, spin, quiet clean shutdown.

SIGINT, SIGTERM and SIGHUP only ask the executor to stop (no KeyboardInterrupt raised at a
random point), so the node's ``close()`` always runs and a recording is finished, not cut.

Every ``--params-file`` of the ROS arguments is read first by the project's one YAML reader
(:func:`lv_aeroelastic.storage.config.read_yaml`), as the offline tool reads it: ROS's own
parser lets a key given twice silently win, so such a file is refused at start-up with one
line naming the file and the line (exit status 2). Malformed ROS arguments (``-p`` without a
rule) end in one line too, not in rclpy's traceback.
"""

from __future__ import annotations

import os
import re
import signal
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from .parameters import override_names, warn_unknown
from ..errors import did_you_mean, ParameterError
from ..storage.config import read_yaml

EXECUTOR_ENV = 'LV_AEROELASTIC_EXECUTOR'


def make_executor():
    """
    Return the executor: ``events`` (default) or ``single`` via $LV_AEROELASTIC_EXECUTOR.

    Measured by ``make bench`` on 2 shared cores: the events executor halves the CPU of a
    1 kHz node (about 27 % of a core against 57 %) with no worse tick jitter (p99 1.4 ms
    against 1.6 ms), so it is the default; ``single`` remains for comparison.
    """
    if os.environ.get(EXECUTOR_ENV, 'events') == 'single':
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def params_files(argv: list[str]) -> list[str]:
    """Return the ``--params-file`` paths of every ``--ros-args`` section of ``argv``."""
    files, ros = [], False
    args = iter(argv)
    for arg in args:
        if arg == '--ros-args':
            ros = True
        elif arg == '--' and ros:
            ros = False   # the end of a ROS section
        elif ros and arg == '--params-file':
            path = next(args, None)
            if path is not None:
                files.append(path)
    return files


def check_params_files(argv: list[str]) -> dict:
    """
    Read every ``--params-file`` with the one YAML reader: ParameterError (file, line).

    Return each file's section names (path -> names), for :func:`warn_sections`.
    """
    sections = {}
    for path in params_files(argv):
        document = read_yaml(path, 'parameters file')
        sections[path] = [str(k) for k in document] if isinstance(document, dict) else []
    return sections


def warn_sections(node_name: str, sections: dict) -> None:
    """
    Warn of a params file with no section for this node (a misspelt node name, say).

    ROS skips such a file without a word. A section counts when its last name is the node's
    or holds a wildcard (``/**``, ``/ns/*``).
    """
    logger = rclpy.logging.get_logger(node_name)
    for path, names in sections.items():
        if any(n.rstrip('/').split('/')[-1] in (node_name, '*', '**') or '*' in n
               for n in names):
            continue
        logger.warning(f'parameters file {path} has no section for {node_name} or /** and '
                       f'gives it nothing; {did_you_mean(names[0] if names else "", [node_name])}'
                       f'its sections: {", ".join(names) or "none"}')


def init(args) -> None:
    """rclpy.init; malformed ROS arguments (``-p`` without a rule, say): ParameterError."""
    from rclpy.impl.implementation_singleton import rclpy_implementation
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy_implementation.RCLError as err:
        # one line: rcl's message without its source locations (", at .../arguments.c:356")
        text = re.sub(r',? at \S+:\d+', '', str(err)).strip()
        raise ParameterError(f'bad ROS arguments: {text}') from None


def run(name: str, make_node: Callable, errors: tuple = (), args=None) -> int:
    """Run ``make_node()`` until a signal, shutdown or its ``done`` attribute; return a code."""
    try:
        sections = check_params_files(sys.argv if args is None else args)
        init(args)
    except ParameterError as err:
        print(f'{name}: {err}', file=sys.stderr)
        return 2
    stop = []

    def request_stop(signum, _frame):
        stop.append(signum)

    # SIGHUP: the terminal or ssh session went away (by default it ends the process at once)
    previous = {s: signal.signal(s, request_stop)
                for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    node = None
    code = 0
    try:
        try:
            node_name, given = override_names(name)
            warn_sections(node_name, sections)
        except Exception as err:   # the checks only advise: the node runs without them
            print(f'{name}: could not list the parameters given ({err}); unknown ones are not '
                  'warned of', file=sys.stderr)
            given = set()
        node = make_node()
        # a lifecycle node declares at configure and checks then (ros.managed)
        getattr(node, 'check_given_parameters', lambda g: warn_unknown(node, g))(given)
        executor = make_executor()
        executor.add_node(node)
        # spin_once in a loop: EventsExecutor.spin() hangs here (rclpy 7.1.6), and the loop
        # checks the stop request and a finished node (flight_replay) between events
        while rclpy.ok() and not stop and not getattr(node, 'done', False):
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except errors as err:
        print(f'{name}: {err}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            getattr(node, 'close', lambda: None)()
            node.destroy_node()
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)
    return code
