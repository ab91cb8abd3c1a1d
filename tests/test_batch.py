"""The batch path and the single-run path give the same trajectories (issue 6)."""
from __future__ import annotations

import numpy as np
import pytest

from gyroavoid.geometry import Box, Cylinder, Sphere, hexagonal_prism
from gyroavoid.simulation import ObstacleSpec, simulate
from gyroavoid.simulation.batch import RECORD_FIELDS, simulate_batch

from conftest import quad_scenario, satellite_scenario


def _quad_batch(n, seed=3, duration=8.0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        obs = [ObstacleSpec(Sphere(rng.uniform(0.2, 0.5)), [rng.uniform(-1, 1), rng.uniform(-0.4, 0.4), 1.0]),
               ObstacleSpec(Cylinder(0.25, 3.0), [rng.uniform(1.5, 2.0), rng.uniform(-0.5, 0.5), 1.5])]
        out.append(quad_scenario(obs, duration=duration, record_every=5, activation=str(rng.choice(["smooth", "on-off"]))))
    return out


def _same(batch, k, single):
    for name in RECORD_FIELDS:
        if name not in batch.records:
            continue
        b = batch.records[name][k]
        s = getattr(single, name)[:, :1]
        if name == "controls":
            s = s[..., : b.shape[-1]]
        np.testing.assert_allclose(b, s, rtol=0, atol=1e-9, err_msg=name)
    assert batch.metrics[k] == {**single.metrics["vehicles"][0]}


def test_batch_equals_single_runs_quadrotor():
    scs = _quad_batch(5)
    batch = simulate_batch(scs, record=RECORD_FIELDS, dtype=np.float64)
    np.testing.assert_array_equal(batch.t, simulate(scs[0]).t)
    for k, sc in enumerate(scs):
        _same(batch, k, simulate(sc))
    assert batch.vehicle_steps == 5 * scs[0].n_steps


def test_batch_equals_single_runs_satellite():
    rng = np.random.default_rng(5)
    scs = [satellite_scenario([ObstacleSpec(Sphere(rng.uniform(0.5, 1.0)), [-3.5, rng.uniform(-0.3, 0.3), 0.0])],
                              duration=20.0) for _ in range(3)]
    batch = simulate_batch(scs, record=RECORD_FIELDS, dtype=np.float64)
    for k, sc in enumerate(scs):
        _same(batch, k, simulate(sc))


def test_float32_recordings_round_the_same_trajectory():
    scs = _quad_batch(3, seed=8)
    batch = simulate_batch(scs)
    assert batch.position.dtype == np.float32 and set(batch.records) == {
        "position", "velocity", "rotation", "clearance", "controls", "avoidance_weight"}
    for k, sc in enumerate(scs):
        single = simulate(sc)
        np.testing.assert_allclose(batch.position[k], single.position[:, :1], rtol=2e-7, atol=2e-7)
        assert batch.metrics[k] == single.metrics["vehicles"][0]   # metrics come from float64 state


def test_batch_refuses_what_it_cannot_run():
    q = quad_scenario([], duration=2.0)
    with pytest.raises(ValueError, match="dt, duration"):
        simulate_batch([q, quad_scenario([], duration=3.0)])
    with pytest.raises(ValueError, match="unknown fields"):
        simulate_batch([q], record=("position", "attitude"))
    with pytest.raises(ValueError, match="no scenarios"):
        simulate_batch([])


def test_batch_runs_gjk_pairs_as_simulate_does():
    """Pairs without a closed form (a sphere against a convex hull, box–box) are measured by the
    compiled GJK/EPA in the batch too (issue 16; the batch refused them when they needed coal),
    with the single-run trajectories bit for bit."""
    quad_hex = quad_scenario([ObstacleSpec(hexagonal_prism(0.5, 0.2), [0.0, 0.0, 1.0])], duration=2.0)
    sat_box = satellite_scenario([ObstacleSpec(Box((0.5, 0.5, 0.5)), [-3.0, 0.0, 0.0])], duration=2.0)
    for sc in (quad_hex, sat_box):
        batch = simulate_batch([sc, sc], dtype=np.float64, record=("position", "clearance"))
        single = simulate(sc)
        for k in range(2):
            np.testing.assert_array_equal(batch.position[k], single.position[:, :1])
            np.testing.assert_array_equal(batch.clearance[k], single.clearance[:, :1])
