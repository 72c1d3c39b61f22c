# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A managed node records a fault changed while it is inactive, so its bag replays the run.

A HIL manager deactivates the node, sets a fault and activates it again. The change applies
at its time (the simulation's time is the node clock's, inactive or not) and is published on
``faults``; it must be in the recording too, or a replay of the bag runs without it.
"""

from lv_aeroelastic.storage.run_bag_read import read_changes
import pytest
from ros_helpers import call, Listener, start, stop

pytestmark = pytest.mark.ros


def test_a_change_while_inactive_is_recorded(tmp_path):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_msgs.msg import Float64
    bag = tmp_path / 'managed'
    node = start('lv_aeroelastic.ros.node', '-p', 'managed:=true', '-p', 'rate_hz:=50.0',
                 '-p', f'record_path:={bag}')
    listener = Listener('inactive_manager')
    try:
        listener.listen(Float64, 'displacement')
        change = listener.node.create_client(ChangeState, 'aeroelastic_node/change_state')
        params = listener.node.create_client(SetParameters, 'aeroelastic_node/set_parameters')

        def go(transition_id):
            request = ChangeState.Request(transition=Transition(id=transition_id))
            assert call(change, request, 20.0, 30.0).success, transition_id

        go(Transition.TRANSITION_CONFIGURE)
        go(Transition.TRANSITION_ACTIVATE)
        assert listener.wait_for('displacement', 5, timeout=30)
        go(Transition.TRANSITION_DEACTIVATE)
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.1)
        answer = call(params, SetParameters.Request(parameters=[
            Parameter(name='fault_frequency_scale', value=value)]))
        assert answer.results[0].successful, answer.results[0].reason
        n = len(listener.got('displacement'))
        go(Transition.TRANSITION_ACTIVATE)
        assert listener.wait_for('displacement', n + 5, timeout=30)
    finally:
        listener.close()
        out = stop(node)
    assert 'Traceback' not in out and 'recording closed' in out, out
    changes = [(t, c) for t, c in read_changes(bag) if 'fault_frequency_scale' in c]
    assert len(changes) == 1 and changes[0][1]['fault_frequency_scale'] == 1.1, changes
    assert changes[0][0] > 0.0
