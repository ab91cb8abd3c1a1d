"""Unit tests of the latching state machine (simulation/latching.py: update_phase).

Each test drives :func:`update_phase` from one hand-made state, so that a change to one
transition rule fails here, whatever the fleet tests happen to exercise (issue 14: capture
without the adjacent-slot test, latching that never releases, and capture that ignores the
attitude error all survived the fleet tests).
"""
from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from gyroavoid._jit import records
from gyroavoid.simulation import Goal, VehicleSpec
from gyroavoid.simulation.latching import (PHASE_FREE, PHASE_LATCHED, PHASE_LATCHING, RELEASE_FACTOR, Latching,
                                           update_phase)
from gyroavoid.simulation.world import VEHICLE_DTYPE, _pack_latching, _pack_vehicle
from gyroavoid.vehicles import SatelliteParams

LATCH = Latching(capture_distance=0.3, capture_angle_deg=5.0, tolerance=0.005, tolerance_deg=0.5)
GOAL = np.array([1.0, 2.0, 3.0])


@numba.njit
def _phase(recs, phase, x, v, R, adj_n, lo, hi, wait):
    return update_phase(recs[0], phase, x, v, R, adj_n, lo, hi, wait)


def _rec(goal_attitude=True):
    v = VehicleSpec(name="s", params=SatelliteParams(), goal=Goal(GOAL, np.eye(3) if goal_attitude else None, 0.01),
                    position=[0.0, 0.0, 0.0])
    recs = records(np.zeros(1, VEHICLE_DTYPE))
    _pack_vehicle(recs[0], v, 0.01, 0)
    _pack_latching(recs[0], LATCH)
    return recs


def rot_z(deg):
    a = math.radians(deg)
    return np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])


def phase(phase0, offset, *, v=(0.0, 0.0, 0.0), R=None, adj=(), wait=False, goal_attitude=True):
    adj_n = np.array(adj, float).reshape(-1, 3) if adj else np.zeros((1, 3))
    return int(_phase(_rec(goal_attitude), phase0, GOAL + np.asarray(offset, float), np.asarray(v, float),
                      np.eye(3) if R is None else R, adj_n, 0, len(adj), wait))


def test_capture_within_distance_and_angle():
    assert phase(PHASE_FREE, [0.1, 0.0, 0.0]) == PHASE_LATCHING
    assert phase(PHASE_FREE, [0.1, 0.0, 0.0], R=rot_z(3.0)) == PHASE_LATCHING
    assert phase(PHASE_FREE, [0.31, 0.0, 0.0]) == PHASE_FREE          # beyond capture_distance


def test_capture_checks_the_attitude_error():
    assert phase(PHASE_FREE, [0.1, 0.0, 0.0], R=rot_z(6.0)) == PHASE_FREE
    assert phase(PHASE_FREE, [0.1, 0.0, 0.0], R=rot_z(6.0), goal_attitude=False) == PHASE_LATCHING


def test_capture_needs_the_adjacent_slot_test():
    # the neighbour's slot lies along +x (contact normal +x): an error reaching into it blocks capture
    n = [[1.0, 0.0, 0.0]]
    assert phase(PHASE_FREE, [0.1, 0.0, 0.0], adj=n) == PHASE_FREE
    assert phase(PHASE_FREE, [-0.1, 0.0, 0.0], adj=n) == PHASE_LATCHING
    # ... and so does a velocity that would carry the error into it (e + v/λ)
    assert phase(PHASE_FREE, [-0.1, 0.0, 0.0], v=[100.0, 0.0, 0.0], adj=n) == PHASE_FREE


def test_capture_waits_for_inner_neighbours():
    assert phase(PHASE_FREE, [0.1, 0.0, 0.0], wait=True) == PHASE_FREE


def test_latching_latches_within_the_tolerances():
    assert phase(PHASE_LATCHING, [0.004, 0.0, 0.0]) == PHASE_LATCHED
    assert phase(PHASE_LATCHING, [0.004, 0.0, 0.0], R=rot_z(0.6)) == PHASE_LATCHING
    assert phase(PHASE_LATCHING, [0.006, 0.0, 0.0]) == PHASE_LATCHING


def test_latching_releases_when_the_error_grows():
    far = RELEASE_FACTOR * LATCH.capture_distance + 0.01
    assert phase(PHASE_LATCHING, [far, 0.0, 0.0]) == PHASE_FREE
    assert phase(PHASE_LATCHING, [0.0, 0.0, 0.0], R=rot_z(RELEASE_FACTOR * 5.0 + 0.5)) == PHASE_FREE
    assert phase(PHASE_LATCHING, [RELEASE_FACTOR * LATCH.capture_distance - 0.01, 0.0, 0.0]) == PHASE_LATCHING


@pytest.mark.parametrize("offset", [[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
def test_latched_is_final(offset):
    assert phase(PHASE_LATCHED, offset, R=rot_z(90.0)) == PHASE_LATCHED


def test_without_latching_a_vehicle_stays_free():
    recs = _rec()
    _pack_latching(recs[0], None)
    assert int(_phase(recs, PHASE_LATCHING, GOAL, np.zeros(3), np.eye(3), np.zeros((1, 3)), 0, 0, False)) == PHASE_FREE
