# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``aeroelastic_node`` with ``managed:=true``: a lifecycle node (REP 2002, lifecycle_msgs).

A HIL system manager drives it through ``<node>/change_state`` and reads ``get_state``:

* configure: the parameters are declared and validated and the vehicle file is read; an
  invalid value fails the transition (the node stays unconfigured) and the reason is logged.
* activate: the recording opens (first activation after configure), the timer starts and
  inputs are taken; the simulation clock starts at the first tick.
* deactivate: the timer, inputs and recording stop; the simulation state is kept, its time
  still being the node clock's (the modes are where physics puts them on reactivation).
* cleanup, shutdown: the bag is closed and the topics removed.
* a transition the current state does not have (activate while active, say) is refused with
  a warning, and the node goes on (rclpy's own service raised, ending the process).

In lockstep (:mod:`lv_aeroelastic.ros.lockstep`) every transition leaves the frames able to go
on: an answer that comes while inactive is held, activation offers the open frame again and
takes it, and a cleanup and configure starts again at frame 0.

The simulation and its topics are :class:`~lv_aeroelastic.ros.node.Runtime`, the code of the
plain node.
"""

from __future__ import annotations

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from .node import NODE_NAME, Runtime
from .parameters import warn_unknown
from ..errors import ParameterError


class ManagedAeroelasticNode(LifecycleNode):
    """The lifecycle shell around :class:`~lv_aeroelastic.ros.node.Runtime`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.runtime = Runtime(self)
        self._given: set[str] = set()
        change = self._service_change_state
        change.callback = self._guard(change.callback)
        self.get_logger().info(f'{NODE_NAME}: managed, waiting for configure')

    def _guard(self, change_state):
        """Wrap the change_state service: a transition not available now is refused."""
        def guarded(request, response):
            transition = request.transition
            available = self._state_machine.available_transitions
            if not transition.label and transition.id not in {t[0] for t in available}:
                state = self._state_machine.current_state[1]
                self.get_logger().warn(
                    f'change_state: no transition {transition.id} from {state} (available: '
                    + ', '.join(f'{t[0]} {t[1]}' for t in available) + '); refused')
                response.success = False
                return response
            return change_state(request, response)
        return guarded

    def check_given_parameters(self, given: set[str]) -> None:
        """Keep the names given at start-up: the unknown ones are warned of at configure."""
        self._given = given

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Declare and validate the parameters, read the vehicle, create the topics."""
        try:
            self.runtime.configure()
        except ParameterError as err:
            self.get_logger().error(f'configure failed: {err}')
            self.runtime.cleanup()
            return TransitionCallbackReturn.FAILURE
        warn_unknown(self, self._given)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the recording, start the timer and take inputs."""
        self.runtime.activate()
        self.get_logger().info('active')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the timer, the inputs and the recording."""
        self.runtime.deactivate()
        self.get_logger().info('inactive')
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the bag and remove the topics."""
        self.runtime.cleanup()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the bag (from any state)."""
        self.runtime.cleanup()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop and close everything after a transition raised (back to unconfigured)."""
        self.runtime.cleanup()
        return TransitionCallbackReturn.SUCCESS

    def close(self) -> None:
        """Finish the recording (process exit in any state); safe to call twice."""
        self.runtime.close()
