# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``use_sim_time`` cannot change once the simulation clock has started.

rclpy lets it change live, switching the node's clock between the system time (1.8e9 s) and
``/clock``: the simulation, tied to the old time base, then either stopped for good (its clock
went back to /clock's time, or to 0 without /clock) or had decades to catch up. The node
refuses the change with a reason and keeps running on its clock.
"""

import pytest
from ros_helpers import call, Listener, start, stop

pytestmark = pytest.mark.ros


def test_use_sim_time_is_refused_once_running():
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_msgs.msg import Float64
    node = start('lv_aeroelastic.ros.node', '-p', 'rate_hz:=50.0')
    listener = Listener('sim_time_switch')
    try:
        listener.listen(Float64, 'displacement')
        client = listener.node.create_client(SetParameters, 'aeroelastic_node/set_parameters')
        assert listener.wait_for('displacement', 5, timeout=30)
        value = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=True)
        answer = call(client, SetParameters.Request(parameters=[
            Parameter(name='use_sim_time', value=value)]))
        assert not answer.results[0].successful
        assert 'use_sim_time' in answer.results[0].reason
        n = len(listener.got('displacement'))
        assert listener.wait_for('displacement', n + 10, timeout=20), 'the node stopped'
    finally:
        listener.close()
        out = stop(node)
    assert 'Traceback' not in out, out
