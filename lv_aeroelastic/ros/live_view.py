# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A Foxglove WebSocket live view of a node (``foxglove_port``), on the foxglove-sdk server.

A second sink beside the bag :class:`~lv_aeroelastic.storage.bags.Recorder`, with its
interface: :meth:`LiveView.add_topic` declares a topic under its resolved ROS name with the
same ``ros2msg`` schema a bag carries (:mod:`lv_aeroelastic.storage.msgdefs`), and
:meth:`LiveView.write` serves the CDR bytes the node has already serialized for the bag, so
``config/foxglove_layout.json`` works on a live connection as on a bag. :meth:`LiveView.wants`
tells the node whether to serialize a message for it at all: only for a topic some client
subscribes, at most ``max_rate_hz`` messages per second per topic (wall clock), since each
message served costs some 15-30 us of CPU (the SDK writes one WebSocket frame per message)
and a 1 kHz node publishes thousands a second that no screen shows. What is written goes to
the SDK every POLL_S (20 ms) in one go, so its threads wake 50 times a second, not once a
message.

The SDK's server runs in its own (Rust) threads: :meth:`write` only queues a message for each
subscribed client (a slow client loses its oldest data messages, a vanished one is dropped),
so serving never blocks a tick. What a client asks of the node (parameters, services) is
handed to the node's executor thread through a queue drained by a steady-clock timer, and
done there as any ROS request is: parameters are set through ``node.set_parameters``, so the
node's own on-set-parameters callback accepts or refuses them (a refused value stays, and its
reason goes to the client as an error status); the services run the node's own handlers.
With ``use_sim_time`` the node's clock is broadcast (time capability).

Topics the node publishes latched (transient local: ``flow_state``, ``faults``) are latched
here too: a client that subscribes receives the last message again (so does any other client
subscribed to that topic; the repeat keeps its original log time).
"""

from __future__ import annotations

from concurrent.futures import Future, TimeoutError as FutureTimeout
from pathlib import Path
import queue
import threading
import time
from typing import Callable

from ament_index_python.packages import get_package_share_directory
import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import (Capability, MessageSchema, Parameter as FoxParameter,
                                ParameterType, Service, ServiceSchema, StatusLevel)
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

from ..errors import bounded, RecordingError
from ..storage import msgdefs

POLL_S = 0.02            # the executor picks up client requests within this (steady clock)
REQUESTS_PER_POLL = 2    # client requests served per poll: the rest wait for the next polls
SET_PER_POLL = 8         # parameters one poll sets (each is a node set_parameters call)
MAX_SET_PARAMETERS = 64  # entries of one setParameters request set; the rest are refused
REQUEST_TIMEOUT_S = 5.0  # a client request the executor has not served by then fails
MESSAGE_BACKLOG = 1024   # data messages queued per client before the oldest are dropped


class LiveView:
    """
    The foxglove-sdk WebSocket server of one node, its channels, parameters and services.

    ``services`` maps a relative service name to ``(srv_type, handler)``, the handler a ROS
    service callback ``handler(request, response) -> response`` run on the executor thread.
    ``time_ns`` returns the time to broadcast (or None while there is none); by default the
    node's clock when it runs on ``use_sim_time``, else no time is broadcast.
    Raises RecordingError when the server cannot start (the port taken).
    """

    def __init__(self, node: Node, host: str, port: int,
                 services: dict[str, tuple[type, Callable]] | None = None,
                 time_ns: Callable[[], int | None] | None | str = 'sim',
                 max_rate_hz: float = 0.0):
        self.node = node
        self._context = foxglove.Context()  # this node's channels only, not the global ones
        self._channels: dict = {}   # topic: its foxglove BaseChannel
        self._latched: dict[str, tuple[bytes, int] | None] = {}
        self._replay: set[str] = set()
        self._outbox: list = []   # (channel, data, log time) written since the last flush
        self._subscribers: dict[str, int] = {}   # topic: clients subscribed
        self._due_ns: dict[str, int] = {}        # topic: monotonic time its next one is due
        self._period_ns = int(1e9 / max_rate_hz) if max_rate_hz > 0 else 0
        self._requests: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._closed = False
        self._own_set = False
        if time_ns == 'sim':
            time_ns = (lambda: node.get_clock().now().nanoseconds) \
                if node.get_parameter('use_sim_time').value else None
        self._time_ns = time_ns
        self._last_time_ns = 0
        self._status_ids: set[str] = set()
        capabilities = [Capability.Parameters, Capability.Services]
        if self._time_ns is not None:
            capabilities.append(Capability.Time)
        fox_services = [self._service(name, srv_type, handler)
                        for name, (srv_type, handler) in (services or {}).items()]
        try:
            self.server = foxglove.start_server(
                name=node.get_fully_qualified_name(), host=host, port=port,
                capabilities=capabilities, server_listener=_Listener(self),
                supported_encodings=['cdr'], services=fox_services, context=self._context,
                message_backlog_size=MESSAGE_BACKLOG)
        except Exception as err:  # noqa: B902 - the SDK raises a bare RuntimeError
            raise RecordingError(f'foxglove live view on {url_host(host)}:{port}: {err}') \
                from None
        self.port = self.server.port
        self.url = f'ws://{url_host(host)}:{self.port}'
        # a steady-clock timer: it serves requests while a sim clock stands still
        self._timer = node.create_timer(POLL_S, self._poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        node.add_post_set_parameters_callback(self._parameters_changed)
        node.get_logger().info(f'foxglove live view: {self.url}')

    # the sink interface (the Recorder's) --------------------------------------------------
    def add_topic(self, name: str, type_name: str, qos: dict) -> None:
        """Serve a topic under its resolved name with the ros2msg schema a bag gives it."""
        if name in self._channels:
            return
        schema = Schema(name=msgdefs.normalize(type_name), encoding='ros2msg',
                        data=msgdefs.definition(type_name).encode())
        # the SDK's own channel under the Python wrapper: log() without per-call checks
        self._channels[name] = Channel(name, schema=schema, message_encoding='cdr',
                                       context=self._context).base
        if qos.get('durability') == 'transient_local':
            self._latched[name] = None

    def serves(self, topic: str) -> bool:
        """Whether ``topic`` is latched or a client subscribes it (no rate budget taken)."""
        return topic in self._latched or bool(self._subscribers.get(topic))

    def wants(self, topic: str) -> bool:
        """
        Return whether to serve the next message of ``topic`` (then :meth:`write` it).

        A latched topic always (its last message is kept for later subscribers); another
        one while a client subscribes it, at most ``max_rate_hz`` a second.
        """
        if topic in self._latched:
            return True
        if not self._subscribers.get(topic):
            return False
        if self._period_ns:
            now = time.monotonic_ns()
            if now < self._due_ns.get(topic, 0):
                return False
            self._due_ns[topic] = now + self._period_ns
        return True

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Queue one CDR message for the clients subscribed to ``topic`` (never blocks)."""
        channel = self._channels.get(topic)
        if channel is None:
            return
        if topic in self._latched:
            self._latched[topic] = (data, log_time_ns)
        self._outbox.append((channel, data, log_time_ns))

    def _flush(self) -> None:
        """Hand the queued messages to the SDK at once: its threads wake once for them all."""
        if self._replay:
            self._replay_latched()
        outbox, self._outbox = self._outbox, []
        for channel, data, log_time_ns in outbox:
            channel.log(data, log_time_ns)

    def close(self) -> None:
        """Stop the server; pending client requests fail. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._fail_pending()
        self.node.destroy_timer(self._timer)
        self.node.remove_post_set_parameters_callback(self._parameters_changed)
        self.server.stop()
        for channel in self._channels.values():
            channel.close()

    # requests from the SDK's threads, served on the executor thread --------------------------
    def call(self, function: Callable, *args):
        """Run ``function(*args)`` on the node's executor thread; return its result."""
        future: Future = Future()
        with self._lock:
            if self._closed:
                raise RuntimeError('the live view is closed')
            self._requests.put((future, function, args))
        try:
            return future.result(timeout=REQUEST_TIMEOUT_S)
        except FutureTimeout:
            future.cancel()  # not done later either: the client has had its answer
            raise

    def _poll(self) -> None:
        self._flush()
        answers = []
        for _ in range(REQUESTS_PER_POLL):
            try:
                future, function, args = self._requests.get_nowait()
            except queue.Empty:
                break
            if not future.set_running_or_notify_cancel():
                continue
            try:
                answers.append((future.set_result, function(*args)))
            except Exception as err:  # noqa: B902 - handed to the waiting client thread
                answers.append((future.set_exception, err))
        if self._time_ns is not None:
            now_ns = self._time_ns()
            if now_ns and now_ns != self._last_time_ns:
                self._last_time_ns = now_ns
                self.server.broadcast_time(now_ns)
        # answered after the time they led to (a pause's held clock) has gone out
        for answer, value in answers:
            answer(value)

    def _fail_pending(self) -> None:
        while True:
            try:
                future, _, _ = self._requests.get_nowait()
            except queue.Empty:
                return
            future.set_exception(RuntimeError('the live view is closed'))

    def _replay_latched(self) -> None:
        topics, self._replay = self._replay, set()
        for topic in topics:
            last = self._latched.get(topic)
            if last is not None:
                self._channels[topic].log(*last)

    def subscribed(self, topic: str, change: int) -> None:
        """Count a client (un)subscribing ``topic``; a latched one sends its last again."""
        with self._lock:
            self._subscribers[topic] = max(0, self._subscribers.get(topic, 0) + change)
        if change > 0 and topic in self._latched:
            self._replay = self._replay | {topic}

    # parameters ---------------------------------------------------------------------------
    def get_parameters(self, names: list[str]) -> list[FoxParameter]:
        """Return the node's parameters named (all of them for none) as protocol parameters."""
        params = self.node.get_parameters_by_prefix('')
        if names:
            params = {name: params[name] for name in names if name in params}
        return [to_foxglove(p) for _, p in sorted(params.items())]

    def request_set(self, changes: list[FoxParameter]) -> list[FoxParameter]:
        """
        Serve a client's setParameters (on the SDK's thread); return the values now.

        At most MAX_SET_PARAMETERS entries are set, SET_PER_POLL per poll of the executor
        (each entry is a set_parameters call of the node: validated, applied, logged), so one
        request cannot hold the node's ticks; the client is told of the rest by a status, and
        the answer holds the values, after the request, of the entries set.
        """
        taken = changes[:MAX_SET_PARAMETERS]
        if len(changes) > len(taken):
            text = (f'setParameters of {len(changes)} entries: the first {len(taken)} set, '
                    f'the other {len(changes) - len(taken)} refused (at most '
                    f'{MAX_SET_PARAMETERS} per request)')
            self.server.publish_status(text, StatusLevel.Error, 'parameters:too_many')
            self.node.get_logger().warn(f'foxglove client: {text}')
        for k in range(0, len(taken), SET_PER_POLL):
            self.call(self.set_parameters, taken[k:k + SET_PER_POLL], False)
        return self.call(self.get_parameters, list(dict.fromkeys(c.name for c in taken)))

    def set_parameters(self, changes: list[FoxParameter], answer: bool = True
                       ) -> list[FoxParameter] | None:
        """Set each through the node (its callbacks decide); return the values now."""
        for change in changes:
            ok, reason = self._set_one(change)
            status_id = f'parameter:{change.name}'
            if ok:
                if status_id in self._status_ids:
                    self._status_ids.discard(status_id)
                    self.server.remove_status([status_id])
            else:
                self._status_ids.add(status_id)
                self.server.publish_status(f'{bounded(change.name)} refused: {reason}',
                                           StatusLevel.Error, status_id)
                self.node.get_logger().warn(
                    f'foxglove client: {bounded(change.name)} refused: {bounded(reason, 300)}')
        return self.get_parameters([change.name for change in changes]) if answer else None

    def _set_one(self, change: FoxParameter) -> tuple[bool, str]:
        node = self.node
        if not node.has_parameter(change.name):
            return False, 'no such parameter'
        current = node.get_parameter(change.name)
        try:
            value = from_foxglove(change.get_value(), current.type_)
            self._own_set = True
            try:
                result: SetParametersResult = node.set_parameters(
                    [Parameter(change.name, value=value)])[0]
            finally:
                self._own_set = False
        except (rclpy.exceptions.ParameterException, TypeError, ValueError) as err:
            return False, str(err)
        return result.successful, result.reason

    def _parameters_changed(self, parameters: list[Parameter]) -> None:
        # a change from ROS (not from a client here: the SDK sends those back itself)
        if not self._own_set and not self._closed:
            self.server.publish_parameter_values([to_foxglove(p) for p in parameters])

    # services -----------------------------------------------------------------------------
    def _service(self, name: str, srv_type: type, handler: Callable) -> Service:
        request_text, response_text = service_definitions(srv_type)
        type_name = srv_type.__module__.split('.')[0] + '/srv/' + srv_type.__name__

        def schema(part: str, text: str) -> MessageSchema:
            return MessageSchema(encoding='cdr', schema=Schema(
                name=f'{type_name}_{part}', encoding='ros2msg', data=text.encode()))

        def serve(request) -> bytes:
            return self.call(self._serve, srv_type, handler, request.payload)

        return Service(self.node.resolve_service_name(name),
                       schema=ServiceSchema(name=type_name,
                                            request=schema('Request', request_text),
                                            response=schema('Response', response_text)),
                       handler=serve)

    @staticmethod
    def _serve(srv_type: type, handler: Callable, payload: bytes) -> bytes:
        try:
            request = deserialize_message(payload, srv_type.Request)
        except Exception:  # noqa: B902 - an empty request may come without its dummy byte
            request = srv_type.Request()
        check_request(srv_type, request, payload)
        return serialize_message(handler(request, srv_type.Response()))


class _Listener(foxglove.ServerListener):
    """The SDK's callbacks (its threads): requests go to the executor thread."""

    def __init__(self, view: LiveView):
        self.view = view

    def on_subscribe(self, client, channel) -> None:
        self.view.subscribed(channel.topic, 1)

    def on_unsubscribe(self, client, channel) -> None:
        self.view.subscribed(channel.topic, -1)

    def on_get_parameters(self, client, param_names, request_id=None):
        try:
            return self.view.call(self.view.get_parameters, list(param_names))
        except (RuntimeError, FutureTimeout):
            return []

    def on_set_parameters(self, client, parameters, request_id=None):
        try:
            return self.view.request_set(list(parameters))
        except (RuntimeError, FutureTimeout):
            return []


def url_host(host: str) -> str:
    """Return a host as a URL writes it: an IPv6 address in brackets (``[::1]``)."""
    return f'[{host}]' if ':' in host and not host.startswith('[') else host


def check_request(srv_type: type, request, payload: bytes) -> None:
    """
    Refuse a service request whose bytes hold more than its type's fields (ValueError).

    As a ROS client cannot send a std_srvs/Trigger request with data (``ros2 service call``
    refuses an unknown field), a Foxglove client's request with bytes beyond the message's
    own (past its CDR alignment padding) is refused, and nothing is done: it cannot mean what
    its sender meant by them. The client receives the reason as the call's failure.
    """
    own = serialize_message(request)
    extra = payload[len(own):]
    if len(extra) > 8 or any(extra):
        name = srv_type.__module__.split('.')[0] + '/srv/' + srv_type.__name__
        raise ValueError(f'{name} takes {"no request data" if len(own) <= 8 else "its fields"}'
                         f'; {len(payload)} bytes refused, nothing done')


def to_foxglove(p: Parameter) -> FoxParameter:
    """Return a ROS parameter as a protocol parameter (a whole double stays a double)."""
    t, value = p.type_, p.value
    if t == Parameter.Type.NOT_SET:
        return FoxParameter(p.name)
    if t == Parameter.Type.DOUBLE:
        return FoxParameter(p.name, value=float(value), type=ParameterType.Float64)
    if t == Parameter.Type.DOUBLE_ARRAY:
        return FoxParameter(p.name, value=[float(v) for v in value],
                            type=ParameterType.Float64Array)
    if t == Parameter.Type.BYTE_ARRAY:
        return FoxParameter(p.name, value=bytes(b[0] if isinstance(b, bytes) else b
                                                for b in value))
    if t in (Parameter.Type.BOOL_ARRAY, Parameter.Type.INTEGER_ARRAY,
             Parameter.Type.STRING_ARRAY):
        return FoxParameter(p.name, value=list(value))
    return FoxParameter(p.name, value=value)


def from_foxglove(value, declared: Parameter.Type):
    """
    Return a protocol value as the declared ROS type takes it.

    JSON does not tell 2 from 2.0: a whole number for a double (or double array) parameter is
    widened to float; anything else goes as it came and the node's validation decides.
    """
    if value is None:
        raise ValueError('a parameter cannot be unset')
    number = (int, float)
    if declared == Parameter.Type.DOUBLE and isinstance(value, number) \
            and not isinstance(value, bool):
        return float(value)
    if declared == Parameter.Type.DOUBLE_ARRAY and isinstance(value, list) and all(
            isinstance(v, number) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    return value


def service_definitions(srv_type: type) -> tuple[str, str]:
    """Return the ``ros2msg`` texts of a service's request and response, with dependencies."""
    package = srv_type.__module__.split('.')[0]
    path = Path(get_package_share_directory(package)) / 'srv' / f'{srv_type.__name__}.srv'
    request, _, response = ('\n' + path.read_text()).partition('\n---\n')
    return tuple(_with_dependencies(package, part.lstrip('\n')) for part in (request, response))


def _with_dependencies(package: str, own: str) -> str:
    """``own`` then each message type it uses, as a rosbag2 definition appends them."""
    parts, seen = [own], set()
    for dep in msgdefs.dependencies(package, own):
        for name, text in msgdefs.sections(f'\n{msgdefs.SEPARATOR}\nMSG: {dep}\n'
                                           + msgdefs.definition(dep)).items():
            if name and name not in seen:
                seen.add(name)
                parts.append(f'\n{msgdefs.SEPARATOR}\nMSG: {name}\n{text}')
    return ''.join(parts)
