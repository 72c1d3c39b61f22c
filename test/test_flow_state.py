# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Flow-state logic: thresholds, hysteresis, tie-break, gating, angle-of-attack bias."""

import math

from lv_aeroelastic.core.flow_state import check_inputs, FairingFlow, Regime
from lv_aeroelastic.errors import InputError
import pytest


def test_thresholds_and_hysteresis():
    flow = FairingFlow(0.5, 0.2, 0.01)
    flow.set_inputs(True, 0.0, 0.0)
    assert [s.changed for s in flow.sides] == [False, False]
    flow.reconcile(0.6)
    assert flow.sides[0].changed and flow.sides[0].target == -1.0
    flow.reconcile(0.4)                 # inside the band: stays changed
    assert flow.sides[0].changed
    flow.reconcile(0.29)                # back by more than h: reverts
    assert not flow.sides[0].changed
    flow.reconcile(-0.51)
    assert flow.sides[1].changed and flow.sides[1].target == 1.0
    crossings = {c.side: c for c in flow.crossings()}
    assert crossings[1].level == pytest.approx(-0.3) and crossings[1].direction == 1
    assert crossings[0].level == pytest.approx(0.5) and crossings[0].direction == 1


def test_tie_break_at_zero_and_initial_forces():
    flow = FairingFlow(0.0, 0.0, 0.01)
    flow.active = True
    flow.start(0.0)                     # exactly at rest: A changed, fully developed
    assert flow.sides[0].changed and not flow.sides[1].changed
    assert flow.sides[0].force == -1.0
    flow.start(0.0, 0.5)                # on the level but moving: A ramps from 0
    assert flow.sides[0].force == 0.0 and flow.slopes()[0] == pytest.approx(-100.0)
    flow = FairingFlow(0.5, 0.0, 0.01)
    flow.active = True
    flow.start(1.0)                     # beyond z_cr: fully developed (Figs. 7-9)
    assert flow.force == -1.0


def test_ramp_turns_around_where_it_is():
    flow = FairingFlow(0.5, 0.0, 0.01)
    flow.set_inputs(True, 0.0, 0.6)
    flow.advance(0.004)
    assert flow.force == pytest.approx(-0.4)
    flow.toggle(0)
    assert flow.slopes()[0] == pytest.approx(100.0)
    assert flow.time_to_ramp_end() == pytest.approx(0.004)


def test_regime_exit_targets_zero():
    flow = FairingFlow(0.5, 0.0, 0.01)
    flow.set_inputs(True, 0.0, 1.0)
    flow.advance(0.02)
    flow.set_inputs(False, 0.0, 1.0)
    assert [s.target for s in flow.sides] == [0.0, 0.0]
    assert list(flow.crossings()) == []


def test_angle_of_attack_bias_shifts_thresholds():
    flow = FairingFlow(0.5, 0.0, 0.01, aoa_per_unit_z_deg=2.0)
    flow.set_inputs(True, 1.0, 0.0)    # alpha/k = 0.5: thresholds 0 and -1
    levels = sorted(c.level for c in flow.crossings())
    assert levels == pytest.approx([-1.0, 0.0])
    flow.set_inputs(True, 2.0, 0.0)    # bias beyond z_cr: side A stays changed at z = 0
    assert flow.sides[0].changed


def test_regime_hysteresis():
    regime = Regime(0.85, 0.95, 0.01, 4.0, 0.5)
    assert not regime.update(0.84, 0.0)
    assert regime.update(0.86, 0.0)
    assert regime.update(0.845, 0.0)        # inside the band below mach_min: stays
    assert not regime.update(0.839, 0.0)
    assert regime.update(0.90, math.radians(3.9))
    assert regime.update(0.90, math.radians(4.3))
    assert not regime.update(0.90, math.radians(4.6))
    assert not regime.update(0.90, math.radians(4.3))  # re-entry needs |alpha| <= aoa_max


@pytest.mark.parametrize('mach,aoa', [(math.nan, 0.0), (0.9, math.inf), (-0.1, 0.0),
                                      (51.0, 0.0), (0.9, 3.2)])
def test_bad_inputs_refused(mach, aoa):
    with pytest.raises(InputError):
        check_inputs(mach, aoa)
