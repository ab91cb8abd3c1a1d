"""Broad phase (simulation/broadphase.py): the spatial grid finds exactly the pairs brute force finds."""
from __future__ import annotations

import numpy as np
import pytest

from gyroavoid.simulation.broadphase import BROAD_ALL, BROAD_GRID, pairs_numpy


def _reference(c, r, margin):
    """Pairs a < b with ‖c_a − c_b‖ − r_a − r_b < margin, by a plain double loop."""
    out = []
    for a in range(len(c)):
        for b in range(a + 1, len(c)):
            if np.sqrt(((c[a] - c[b]) ** 2).sum()) - r[a] - r[b] < margin:
                out.append((a, b))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def test_grid_equals_brute_force_on_random_configurations():
    rng = np.random.default_rng(7)
    total = 0
    for trial in range(300):
        n = int(rng.integers(0, 150))
        spread = float(rng.choice([0.01, 1.0, 10.0, 1e4]))
        c = rng.normal(size=(n, 3)) * spread + rng.uniform(-1e3, 1e3, 3)
        r = rng.uniform(0.0, 1.5, n) * rng.choice([0.0, 1.0])    # sometimes all radii zero
        margin = float(rng.choice([0.0, rng.uniform(0.0, 5.0)]))
        grid = pairs_numpy(c, r, margin, BROAD_GRID)
        brute = pairs_numpy(c, r, margin, BROAD_ALL)
        np.testing.assert_array_equal(grid, brute, err_msg=f"trial {trial}")
        np.testing.assert_array_equal(grid, _reference(c, r, margin), err_msg=f"trial {trial}")
        total += len(grid)
    assert total > 1000    # the configurations do produce pairs


def test_grid_handles_clusters_coincident_points_and_a_lone_far_vehicle():
    rng = np.random.default_rng(3)
    c = np.vstack([np.zeros((40, 3)),                       # 40 vehicles at one point
                   rng.normal(size=(60, 3)) * 0.2,          # a dense cluster: many pairs per cell
                   [[1e9, -1e9, 3e8]]])                     # one vehicle very far away
    r = np.full(len(c), 0.1)
    grid = pairs_numpy(c, r, 0.5)
    np.testing.assert_array_equal(grid, _reference(c, r, 0.5))
    assert len(grid) > 40 * 39 // 2
    assert not np.any(grid == len(c) - 1)


def test_pair_on_the_margin_is_left_out_and_pairs_are_sorted_once():
    # gap exactly 1.0 with margin 1.0: not a candidate (strict), as in the kernel's test
    c = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 2.4, 0.0]])
    r = np.array([1.0, 1.0, 0.5])
    np.testing.assert_array_equal(pairs_numpy(c, r, 1.0), [[0, 2]])
    np.testing.assert_array_equal(pairs_numpy(c, r, 1.0 + 1e-12), [[0, 1], [0, 2]])
    # a lattice: each pair once, sorted by (a, b)
    g = np.stack(np.meshgrid(np.arange(6), np.arange(6), np.arange(6), indexing="ij"), -1).reshape(-1, 3) * 1.0
    p = pairs_numpy(g, np.full(len(g), 0.3), 0.5)
    assert np.all(p[:, 0] < p[:, 1])
    keys = p[:, 0] * len(g) + p[:, 1]
    assert np.all(np.diff(keys) > 0)
    assert len(p) == 3 * 6 * 6 * 5   # only the 6-neighbours of a unit lattice are within 0.5 + 0.6


@pytest.mark.parametrize("n", [0, 1, 2])
def test_tiny_fleets(n):
    c = np.zeros((n, 3))
    p = pairs_numpy(c, np.ones(n), 0.1)
    assert p.shape == (n * (n - 1) // 2, 2)


def test_simulation_with_grid_and_with_every_pair_is_identical():
    """The broad phase only decides which pairs are measured: a run with the grid and one
    testing every pair must agree bit for bit (hexagonal prisms, so coal measures them)."""
    from gyroavoid.scenarios import loads_scenario
    from gyroavoid.simulation import simulate

    s = loads_scenario("""
        name = "bp"
        duration = 12.0
        dt = 0.01
        [fleet]
        count = 14
        model = "satellite"
        seed = 2
        shape = { type = "hexagonal_prism", circumradius = 0.3, thickness = 0.1 }
        controller = { detection_range = 1.0 }
        start = { kind = "random_box", size = [5.0, 5.0, 5.0], min_gap = 0.3 }
        formation = { kind = "grid", spacing = 1.2 }
    """)
    a = simulate(s, broad_phase=BROAD_GRID)
    b = simulate(s, broad_phase=BROAD_ALL)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.clearance, b.clearance)
    assert a.metrics["proximity"] == b.metrics["proximity"]
    assert a.metrics["fleet"]["max_vehicle_pairs"] >= 2     # vehicles did interact
    assert np.isfinite(a.clearance).mean() > 0.2
