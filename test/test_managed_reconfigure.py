# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A lifecycle node configures again after cleanup (a HIL manager's reset).

configure, activate, deactivate, cleanup, configure, activate on one real managed
``aeroelastic_node`` process: the second configure must succeed (it failed with
``buffet_psd_frequency_hz is not initialized``), outputs must flow again, and the second
configuration must start from the initial condition, recording to a bag of its own.
"""

import time

from lv_aeroelastic.storage.runfiles import read_run
import pytest
from ros_helpers import call, CONFIG, Listener, start, stop

pytestmark = pytest.mark.ros


CASES = {'paper': (), 'buffet': ('--params-file', str(CONFIG / 'default_vehicle.yaml')),
         'vehicle': ('-p', f'vehicle:={CONFIG / "vehicles" / "two_mode_example.yaml"}')}


@pytest.mark.parametrize('extra', CASES.values(), ids=CASES.keys())
def test_configure_again_after_cleanup(extra, tmp_path):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from std_msgs.msg import Float64
    node = start('lv_aeroelastic.ros.node', '-p', 'managed:=true', '-p', 'rate_hz:=200.0',
                 '-p', f'record_path:={tmp_path / "rec"}', '-p', 'lockstpe:=false', *extra)
    listener = Listener('lifecycle_manager')
    try:
        sub = listener.listen(Float64, 'displacement')
        change = listener.node.create_client(ChangeState, 'aeroelastic_node/change_state')
        get = listener.node.create_client(GetState, 'aeroelastic_node/get_state')

        round_ = 0

        def go(transition_id, label):
            request = ChangeState.Request(transition=Transition(id=transition_id))
            assert call(change, request, 20.0, 30.0).success, (transition_id, label, round_)
            assert call(get, GetState.Request(), 20.0, 30.0).current_state.label == label

        firsts = []
        for round_ in range(2):
            go(Transition.TRANSITION_CONFIGURE, 'inactive')
            deadline = time.monotonic() + 30   # the new publisher matched: no sample lost
            while sub.get_publisher_count() == 0:
                assert time.monotonic() < deadline, 'no displacement publisher'
                time.sleep(0.02)
            n = len(listener.got('displacement'))
            go(Transition.TRANSITION_ACTIVATE, 'active')
            assert listener.wait_for('displacement', n + 50, timeout=30), round_
            firsts.append(listener.got('displacement')[n][1].data)
            go(Transition.TRANSITION_DEACTIVATE, 'inactive')
            go(Transition.TRANSITION_CLEANUP, 'unconfigured')
            while sub.get_publisher_count() > 0:   # the old publisher gone from the graph
                assert time.monotonic() < deadline + 60, 'the old publisher stays'
                time.sleep(0.02)
    finally:
        listener.close()
        out = stop(node)
    assert 'Traceback' not in out and 'failed' not in out, out
    # a misspelt parameter is warned of at each configure (where the node declares its own)
    assert out.count("'lockstpe' is not a parameter of aeroelastic_node and is ignored; "
                     "did you mean 'lockstep'?") == 2, out
    assert out.count('is not a parameter of') == 2, out
    # each configuration starts from the initial condition (z(0) = 1 for the paper's mode)
    assert firsts[0] == firsts[1], firsts
    if not extra:
        assert firsts == [1.0, 1.0]
    # one complete bag per configuration (the second beside the first, never over it)
    bags = sorted(tmp_path.glob('rec*'))
    assert len(bags) == 2, bags
    runs = [read_run(bag) for bag in bags]
    assert [run.displacement[0] for run in runs] == firsts
    assert all(run.time_s[0] == 0.0 and run.time_s.size >= 50 for run in runs)
