# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The ``main()`` shared by the lv_aeroelastic nodes: init, spin, quiet clean shutdown.

SIGINT and SIGTERM only ask the executor to stop (no KeyboardInterrupt raised at a random
point), so the node's ``close()`` always runs and a recording is finished, not cut.
"""

from __future__ import annotations

import signal
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


def run(name: str, make_node: Callable, errors: tuple = (), args=None) -> int:
    """Run ``make_node()`` until a signal, shutdown or its ``done`` attribute; return a code."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []

    def request_stop(signum, _frame):
        stop.append(signum)

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    code = 0
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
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
