"""Scene generators: stated assumptions hold (true signed distances through coal), the same
seed gives the same scene, densities are consistent, bad parameters are named."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gyroavoid.geometry.proximity import proximity
from gyroavoid.geometry.shapes import Box, Pose, Sphere
from gyroavoid.scenarios.generators import GENERATORS, MODEL_SETTINGS, generate, obstacle_volume_fraction
from gyroavoid.simulation import ObstacleSpec
from gyroavoid.vehicles import SatelliteParams

try:
    import trimesh  # noqa: F401  (the mesh extra: mesh-trap reads the built-in meshes)
    KINDS = list(GENERATORS)
except ImportError:   # pragma: no cover
    KINDS = [k for k in GENERATORS if k != "mesh-trap"]
MODELS = list(MODEL_SETTINGS)


def _d(a, pa, b, pb):
    return proximity(a, pa, b, pb).distance


def _check(scene, detect_in_time=False):
    sc = scene.scenario
    v = sc.vehicles[0]
    p = scene.params
    obs = sc.obstacles
    assert p["placed"] == len(obs)
    for i, o in enumerate(obs):
        po = Pose(o.position, o.attitude)
        need = p["free_margin"] + (v.controller.detection_range if detect_in_time else 0.0)
        assert _d(v.shape, Pose(v.position), o.shape, po) >= need - 1e-9
        assert _d(v.shape, Pose(v.goal.position), o.shape, po) >= p["free_margin"] - 1e-9
        if "separation" not in p:   # mesh-trap: its pieces form one solid (and stand on the ground)
            continue
        for o2 in obs[:i]:
            assert _d(o2.shape, Pose(o2.position, o2.attitude), o.shape, po) >= p["separation"] - 1e-9
    assert 0.0 <= scene.density < 1.0
    vol = float(np.prod(scene.corridor_hi - scene.corridor_lo))
    assert scene.obstacles_per_m3 == pytest.approx(len(obs) / vol)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", KINDS)
def test_assumptions_hold_for_many_seeds(kind, model):
    placed = 0
    for seed in range(12):
        scene = generate(kind, seed, model)
        _check(scene)
        placed += scene.params["placed"]
        assert scene.scenario.name == f"{kind}-{model}-{seed}"
    assert placed >= 12


@pytest.mark.parametrize("kind", ["sphere-field", "boxes", "mixed"])
def test_detection_in_time(kind):
    for seed in range(6):
        scene = generate(kind, seed, "quadrotor", detect_in_time=True, count=10)
        _check(scene, detect_in_time=True)
        assert scene.params["detect_in_time"] is True


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_scene(kind, model):
    a, b = generate(kind, 5, model), generate(kind, 5, model)
    c = generate(kind, 6, model)
    assert a.params == b.params and a.density == b.density
    assert np.array_equal(a.start, b.start) and np.array_equal(a.goal, b.goal)
    assert len(a.scenario.obstacles) == len(b.scenario.obstacles)
    for o1, o2 in zip(a.scenario.obstacles, b.scenario.obstacles):
        assert o1.shape == o2.shape and np.array_equal(o1.position, o2.position)
        assert np.array_equal(o1.attitude, o2.attitude) and o1.appears_at == o2.appears_at
    if kind != "trap":
        assert not np.array_equal(a.start, c.start) or a.density != c.density


def test_popup_obstacles_appear_on_the_path_before_the_vehicle():
    for seed in range(8):
        scene = generate("popup", seed, "quadrotor", count=2)
        v = scene.scenario.vehicles[0]
        assert v.reference is not None and v.controller.desired_velocity == "project"
        T = scene.params["reference_time"]
        for o in scene.scenario.obstacles:
            assert 0.0 < o.appears_at < T
            xr, _ = v.reference.evaluate([o.appears_at])
            # when it appears, the reference point is appear_distance before its surface (to 2 cm: the
            # worst shortfall measured over seeds 0-39 is 1.25 cm; the slack was 0.35 m, 28 times that)
            gap = _d(v.shape, Pose(xr[0]), o.shape, Pose(o.position, o.attitude))
            assert gap >= scene.params["appear_distance"] - v.shape.bounding_radius - 0.02


def test_trap_geometry_aligns_start_obstacle_goal():
    for model in MODELS:
        for seed in range(5):
            s = generate("trap", seed, model)
            assert np.allclose(s.start[1:], s.goal[1:])          # start–goal line ⟂ the wall
            (o,) = s.scenario.obstacles
            assert isinstance(o.shape, Box)
            half = 0.5 * np.array(o.shape.size)
            assert np.all(np.abs(s.start[1:] - o.position[1:]) < half[1:])   # the line meets the face
            s = generate("trap", seed, model, shape="sphere", jitter=0.0)
            (o,) = s.scenario.obstacles
            assert isinstance(o.shape, Sphere) and np.allclose(o.position[1:], s.start[1:])


def test_controller_overrides_and_bad_parameters():
    s = generate("sphere-field", 0, "satellite", controller={"type": "apf", "apf_gain": 0.3})
    c = s.scenario.vehicles[0].controller
    assert c.type == "apf" and c.apf_gain == 0.3 and c.k_x == SatelliteParams().default_controller().k_x
    with pytest.raises(ValueError, match="kind: must be one of"):
        generate("maze", 0)
    with pytest.raises(ValueError, match="model: must be one of"):
        generate("boxes", 0, "submarine")
    with pytest.raises(ValueError, match="colour: unknown parameter"):
        generate("boxes", 0, colour=3)
    with pytest.raises(ValueError, match="radius: must be"):
        generate("boxes", 0, radius=[0.5, 0.1])
    with pytest.raises(ValueError, match="count: must be"):
        generate("boxes", 0, count=-1)
    with pytest.raises(ValueError, match="seed: must be"):
        generate("boxes", -3)


def test_volume_fraction_estimate():
    rng = np.random.default_rng(0)
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
    obs = [ObstacleSpec(Sphere(0.5), [0.0, 0.0, 0.0])]
    frac = obstacle_volume_fraction(obs, lo, hi, rng, samples=200000)
    assert frac == pytest.approx(4 / 3 * math.pi * 0.125 / 8, rel=0.02)
    obs = [ObstacleSpec(Box([1.0, 2.0, 0.5]), [0.0, 0.0, 0.0], np.eye(3))]
    assert obstacle_volume_fraction(obs, lo, hi, rng, samples=200000) == pytest.approx(1.0 / 8, rel=0.02)
    # density grows with the number of obstacles asked for
    few = np.mean([generate("sphere-field", s, "quadrotor", count=3).density for s in range(5)])
    many = np.mean([generate("sphere-field", s, "quadrotor", count=12).density for s in range(5)])
    assert many > 2 * few
