"""Sensing limits in the closed loop (issue 8): what the sensor does not report is not used.

The quadrotor of Fig. 4 flies along +x with its body x axis along the flight direction; a
field-of-view cone about that axis sees the cylinder ahead, a cone about −x never does.
"""
from __future__ import annotations

import numpy as np

from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate, simulate_batch

_FIG4 = "paper-quadrotor"


def _sensor(**kw):
    items = ", ".join(f"{k} = {v}" for k, v in kw.items())
    return [f"vehicles[0].sensor={{ {items} }}"]


def _without_obstacles():
    sc = load_scenario(_FIG4)
    import dataclasses
    return dataclasses.replace(sc, obstacles=())


def test_an_obstacle_outside_the_field_of_view_is_not_used():
    """Looking backwards (axis −x, 90° cone) the cylinder ahead is never reported: the controller
    runs exactly as with no obstacle at all (and flies into it — the true clearance says so)."""
    blind = simulate(load_scenario(_FIG4, overrides=_sensor(fov_deg=90.0, axis=[-1.0, 0.0, 0.0])))
    free = simulate(_without_obstacles())
    assert np.all(blind.avoidance_weight == 0.0)
    assert np.array_equal(blind.position, free.position)
    assert np.array_equal(blind.controls, free.controls)
    m = blind.metrics["vehicles"][0]
    assert m["collided"] and m["unseen_fraction"] > 0.05


def test_the_same_cone_looking_ahead_sees_it_and_avoids():
    ahead = simulate(load_scenario(_FIG4, overrides=_sensor(fov_deg=90.0, axis=[1.0, 0.0, 0.0])))
    m = ahead.metrics["vehicles"][0]
    assert ahead.avoidance_weight.max() > 0.5
    assert not m["collided"] and m["min_clearance_m"] > 0.3 and m["final_position_error_m"] < 0.02


def test_a_perfect_sensor_is_the_same_as_no_sensor():
    plain = simulate(load_scenario(_FIG4))
    perfect = simulate(load_scenario(_FIG4, overrides=_sensor(fov_deg=360.0)))
    assert np.array_equal(plain.position, perfect.position)
    m = perfect.metrics["vehicles"][0]
    assert m["unseen_fraction"] == 0.0 and m["peak_range_error_m"] == 0.0


def test_memory_keeps_an_obstacle_that_left_the_field_of_view():
    """A 60° cone loses the cylinder while passing it; with a memory it is still avoided for a
    while after it left the cone, without one the weight drops to zero as soon as it leaves."""
    forget = simulate(load_scenario(_FIG4, overrides=_sensor(fov_deg=60.0, memory_s=0.0)))
    keep = simulate(load_scenario(_FIG4, overrides=_sensor(fov_deg=60.0, memory_s=3.0)))
    assert (keep.avoidance_weight > 0).sum() > (forget.avoidance_weight > 0).sum()
    assert keep.metrics["vehicles"][0]["unseen_fraction"] < forget.metrics["vehicles"][0]["unseen_fraction"]


def test_range_noise_is_what_the_sensor_reports_and_the_batch_gives_the_same_noise():
    sc = load_scenario("quadrotor-sensor", overrides=["duration=12.0"])
    single = simulate(sc)
    m = single.metrics["vehicles"][0]
    assert 0.0 < m["peak_range_error_m"] and not m["collided"]
    batch = simulate_batch([sc, sc], record_every=sc.record_every, record=("position",), dtype=np.float64)
    for k in range(2):
        assert np.abs(batch.records["position"][k] - single.position).max() < 1e-9
    # another seed is another noise sequence
    other = simulate(load_scenario("quadrotor-sensor", overrides=["duration=12.0", "vehicles[0].sensor.seed=2"]))
    assert np.abs(other.position - single.position).max() > 1e-6
