# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The live solver's deferred event search (core/event_search.py, EventSearch._quiet_time).

Live, a segment's search waits while a bound proves that y_f has neither a peak nor a
crossing before some offset, waits again from where the run got, and is skipped when the
bound reaches the segment's limit. It may only save work: the live run's states at every
tick must be the offline run's bits (the same segments, events and closed forms), on random
vehicles (1-4 modes, buffet, angle-of-attack bias, hysteresis) and random schedules through
the regime; and where segments are short (buffet samples, schedule updates: measured 10 of
29 to 28 of 916) the waits must skip most of the searches, or this would be vacuous.
"""

from lv_aeroelastic.core import event_search
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
import numpy as np
import pytest
from random_cases import random_vehicle
from test_batch_schedule import random_schedule

TICK_HZ = 1000.0
DURATION = 3.0


def run(vehicle, params, live: bool, mach) -> np.ndarray:
    """Return (t, q..., q'...) at every tick, the flight's inputs every 20 ms."""
    sim = Simulation(params, always_active=False, vehicle=vehicle)
    if live:
        sim.go_live()
    rows = []
    for j in range(1, int(DURATION * TICK_HZ) + 1):
        t = j / TICK_HZ
        if j % 20 == 0:
            sim.apply_inputs(t, float(mach(t)), 0.4)
        sim.advance(t)
        s = sim.solver
        rows.append([s.t, *s.q, *s.qd])
    return np.array(rows)


@pytest.mark.parametrize('seed', range(6))
def test_live_waits_give_the_offline_bits_and_skip_most_searches(seed, monkeypatch):
    rng = np.random.default_rng([155, seed])
    data = random_vehicle(rng, buffet=bool(seed % 2), sensors=0)
    if seed >= 2:
        data['schedule'] = random_schedule(rng, data)
    vehicle = vehicle_from_mapping(data)
    params = make_parameters({'aoa_per_unit_z_deg': float(rng.choice([0.0, 0.5])),
                              'buffet_seed': seed})
    start = float(rng.uniform(0.86, 0.9))

    def mach(t):
        return start + 0.03 * t          # into the regime, and through it for some
    searches = []
    first_event = event_search.EventSearch._first_event

    def counted(self, seg, horizon):
        searches.append(self.live)
        return first_event(self, seg, horizon)
    monkeypatch.setattr(event_search.EventSearch, '_first_event', counted)
    offline = run(vehicle, params, False, mach)
    live = run(vehicle, params, True, mach)
    assert np.array_equal(live, offline)
    done, offline_searches = searches.count(True), searches.count(False)
    assert done <= offline_searches
    if 'schedule' in data or 'buffet' in data:
        # segments of one update or buffet interval, most of them without an event
        assert done < 0.5 * offline_searches
