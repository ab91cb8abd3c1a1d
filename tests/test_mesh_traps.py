"""The "mesh-trap" generator (scenarios/mesh_traps.py): U-traps and arches from the built-in meshes,
as CoACD pieces or decomposed exactly — the same scene either way, the same solid, free ends."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("trimesh")

from gyroavoid.geometry.proximity import proximity  # noqa: E402
from gyroavoid.geometry.shapes import Pose, Sphere  # noqa: E402
from gyroavoid.scenarios.generators import generate  # noqa: E402


def _scene(trap, pieces, seed=0):
    return generate("mesh-trap", seed, "quadrotor", trap=trap, pieces=pieces, dt=0.004, duration=60.0)


def _trap_pieces(scene):
    return [o for o in scene.scenario.obstacles if o.name != "ground"]


@pytest.mark.parametrize("trap", ["u", "arch"])
@pytest.mark.parametrize("seed", [0, 7])
def test_mesh_and_exact_pieces_are_the_same_scene_and_solid(trap, seed):
    """Same seed: the same start, goal and ground with either ``pieces``; the CoACD pieces and the
    exact decomposition hold the same points (100,000 random points about the trap: those inside
    one and not the other under 3 % of those inside) and lie at the same distance from the start (within 2 cm)."""
    m, e = _scene(trap, "mesh", seed), _scene(trap, "exact", seed)
    vm, ve = m.scenario.vehicles[0], e.scenario.vehicles[0]
    np.testing.assert_array_equal(vm.position, ve.position)
    np.testing.assert_array_equal(vm.goal.position, ve.goal.position)
    pm, pe = _trap_pieces(m), _trap_pieces(e)
    assert all(o.group for o in pm + pe)
    lo, hi = np.array([-2.5, -2.5, 0.0]), np.array([1.5, 2.5, 4.2])
    pts = np.random.default_rng(1).uniform(lo, hi, size=(100_000, 3))

    def inside(obstacles):
        hit = np.zeros(len(pts), bool)
        for o in obstacles:
            hit |= o.shape.contains((pts - o.position) @ o.attitude)
        return hit
    im, ie = inside(pm), inside(pe)
    # the same points inside (a pose error in one of them would show here, not only in volume)
    assert ie.sum() > 1000 and (im ^ ie).sum() < 0.03 * ie.sum()   # measured: U 0.06–0.07 %, arch 1.5–1.6 %
    probe = Sphere(1e-3)

    def gap(obstacles):
        return min(proximity(probe, Pose(vm.position), o.shape, Pose(o.position, o.attitude)).distance
                   for o in obstacles)
    assert abs(gap(pm) - gap(pe)) < 0.02


@pytest.mark.parametrize("pieces", ["mesh", "exact"])
@pytest.mark.parametrize("trap", ["u", "arch"])
def test_start_and_goal_are_free_and_the_path_meets_the_trap(trap, pieces):
    """The vehicle starts and ends ≥ 1 m from the trap, and the straight start–goal line passes
    inside the U (it must be escaped) or through the arch's opening (it must be threaded)."""
    for seed in range(5):
        scene = _scene(trap, pieces, seed)
        v = scene.scenario.vehicles[0]
        solid = _trap_pieces(scene)
        for p in (v.position, v.goal.position):
            d = min(proximity(v.shape, Pose(p), o.shape, Pose(o.position, o.attitude)).distance for o in solid)
            assert d > 1.0
        line = np.linspace(v.position, v.goal.position, 400)
        hits = [bool(o.shape.contains((line - o.position) @ o.attitude).any()) for o in solid]
        assert any(hits) == (trap == "u")   # the U's bottom is on the line; the arch leaves it open


def test_bad_parameters_name_the_parameter():
    with pytest.raises(ValueError, match="^trap: "):
        generate("mesh-trap", 0, "quadrotor", trap="v")
    with pytest.raises(ValueError, match="^pieces: "):
        generate("mesh-trap", 0, "quadrotor", pieces="hull")
    with pytest.raises(ValueError, match="^wall_height: "):
        generate("mesh-trap", 0, "quadrotor", wall_height=[2.0, 1.0])
    with pytest.raises(ValueError, match="^yaw_deg: "):
        generate("mesh-trap", 0, "quadrotor", yaw_deg=200.0)
    with pytest.raises(ValueError, match="^length: unknown parameter"):   # no corridor here
        generate("mesh-trap", 0, "quadrotor", length=8.0)


@pytest.mark.parametrize("seed, pieces", [(1, "exact"), (4, "exact"), (8, "exact"), (4, "mesh"), (8, "mesh")])
def test_deep_u_trap_is_left_without_collision(seed, pieces):
    """Deep U-traps (walls 2.0–2.5 m) that collided before the contact guard (control/boundary_follow.py):
    seed 1 (exact pieces) came to rest against a side wall, crept in and broke into it at 57.9 s
    (clearance −0.375 m). With the guard the vehicle keeps more than 0.1 m off and climbs out to its goal."""
    from gyroavoid.simulation import simulate
    sc = generate("mesh-trap", seed, "quadrotor", trap="u", pieces=pieces, wall_height=[2.0, 2.5], duration=90.0,
                  dt=0.004).scenario
    m = simulate(sc).metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.1
    assert m["time_to_goal_s"] is not None and m["final_position_error_m"] < 0.05
