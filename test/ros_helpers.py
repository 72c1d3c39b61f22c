# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Real processes (the CLI, nodes) and a real listener node for the tests.

Every test runs in a namespace of its own (:func:`fresh_namespace`, called by an autouse fixture
of test/conftest.py): :func:`start` remaps each node into it (``-r __ns:=NS``; a namespace the
caller gives is nested below it) and :class:`Listener` creates its node there, so the tests'
relative names (``mach``, ``aeroelastic_node/set_parameters``) reach only that test's nodes.
Absolute names (``/clock``, ``/diagnostics``) stay global, within the session's own domain.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config'
_counter = itertools.count(1)
#: The current test's namespace ('' outside tests: tools/bench.py runs in the root namespace).
NAMESPACE = ''


def fresh_namespace() -> str:
    """Start a new namespace for the nodes and listeners created from now on; return it."""
    global NAMESPACE
    NAMESPACE = f'/lv_test_{os.getpid()}_{next(_counter)}'
    return NAMESPACE


def ns(name: str) -> str:
    """Return the absolute name of a relative ``name`` in the current test's namespace."""
    return f'{NAMESPACE}/{name.lstrip("/")}'


def relative_topic(topic: str) -> str:
    """Return a recorded topic name without a test namespace (``/lv_test_1_2/x`` -> ``/x``)."""
    return re.sub(r'^/lv_test_\d+_\d+(?=/)', '', topic)


def _namespaced(ros_args: tuple) -> list:
    """Return ros_args with the node moved into NAMESPACE (below any ``__ns`` it sets)."""
    args = list(ros_args)
    if not NAMESPACE:
        return args
    for i, arg in enumerate(args):
        if arg.startswith('__ns:='):
            args[i] = '__ns:=' + NAMESPACE + '/' + arg[len('__ns:='):].strip('/')
            return args
    return ['-r', f'__ns:={NAMESPACE}', *args]


def run_cli(*args, check=True) -> subprocess.CompletedProcess:
    """Run ``python -m lv_aeroelastic ARGS`` as a user does; assert success unless told."""
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic', *args],
                          capture_output=True, text=True, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def start(module: str, *ros_args: str, env=None, executable=None) -> subprocess.Popen:
    """Start ``python -m module --ros-args ...`` (or ``executable``) in its own process group."""
    cmd = [executable] if executable else [sys.executable, '-m', module]
    ros_args = _namespaced(ros_args)
    cmd += ['--ros-args', *ros_args] if ros_args else []
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env or os.environ.copy(), start_new_session=True)


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout=20.0) -> str:
    """Signal a process, wait for it, return its output."""
    if proc.poll() is None:
        os.killpg(proc.pid, sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
    return out or ''


def call(client, request, timeout: float = 10.0, wait: float | None = 20.0):
    """
    Call a service from the test (a Listener's thread spins the client); return the answer.

    ``wait``: seconds to wait for the service first (None: call at once); ``timeout``:
    seconds for the answer. Either running out fails the test, naming the service.
    """
    if wait is not None:
        assert client.wait_for_service(timeout_sec=wait), f'no service {client.srv_name}'
    future = client.call_async(request)
    deadline = time.monotonic() + timeout
    while not future.done() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert future.done(), f'{client.srv_name} did not answer'
    return future.result()


def wait_subscribed(proc: subprocess.Popen, *publishers, timeout: float = 60.0) -> None:
    """Wait until the node process has subscribed to every publisher (it may start slowly)."""
    deadline = time.monotonic() + timeout
    while any(pub.get_subscription_count() == 0 for pub in publishers):
        assert time.monotonic() < deadline and proc.poll() is None, 'the node never subscribed'
        time.sleep(0.05)
    time.sleep(0.5)   # matched one way: give the other way a moment


def step_clock(clock_pub, t_ns: int, proc: subprocess.Popen, settle: float = 0.15) -> None:
    """Publish /clock = t_ns, give the node ``settle`` s to take it, check it still runs."""
    from rosgraph_msgs.msg import Clock
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
    clock_pub.publish(msg)
    time.sleep(settle)
    assert proc.poll() is None, 'the node stopped'


class Listener:
    """An rclpy node in the test process that records what it hears, spun in a thread."""

    def __init__(self, name='test_listener'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context, namespace=NAMESPACE or None)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages: dict[str, list] = {}
        self._lock = threading.Lock()
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self._running and self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: B902 - shutdown races
                return

    def listen(self, msg_type, topic, qos=10):
        self.messages[topic] = []

        def callback(msg, topic=topic):
            with self._lock:
                self.messages[topic].append((time.monotonic(), msg))
        return self.node.create_subscription(msg_type, topic, callback, qos)

    def got(self, topic):
        with self._lock:
            return list(self.messages.get(topic, []))

    def wait_for(self, topic, count=1, timeout=20.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if len(self.got(topic)) >= count:
                return True
            time.sleep(0.02)
        return False

    def close(self):
        # the spin thread stops first: an executor shut down, or a node destroyed, while the
        # thread waits in it crashes the process (rclpy frees what the wait still uses)
        self._running = False
        self._thread.join(timeout=10)
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
