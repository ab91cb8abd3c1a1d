"""Fleets (issue 4): vehicles as moving obstacles, latching, the [fleet] generator, scaling.

Scenario numbers asserted here are documented in docs/fleet.md.
"""
from __future__ import annotations

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

from gyroavoid.control.gyroscopic import gyroscopic_term
from gyroavoid.control.moving import AXIS_OWN, AXIS_RELATIVE, moving_gyroscopic_sum, moving_gyroscopic_term
from gyroavoid.errors import ScenarioError
from gyroavoid.geometry import Sphere, hexagonal_prism
from gyroavoid.scenarios import load_scenario, loads_scenario, scenario_from_dict
from gyroavoid.scenarios.registry import scenario_source
from gyroavoid.simulation import Goal, Scenario, VehicleSpec, simulate
from gyroavoid.simulation.metrics import summary_lines
from gyroavoid.vehicles import SatelliteParams

SAT = SatelliteParams()


# --------------------------------------------------------------------------- the moving-obstacle term

def _unit(x):
    x = np.asarray(x, float)
    return x / np.linalg.norm(x)


@pytest.mark.parametrize("axis", [AXIS_OWN, AXIS_RELATIVE])
def test_moving_term_does_no_work_and_is_the_paper_term_for_a_still_obstacle(axis):
    rng = np.random.default_rng(4)
    for _ in range(500):
        v, u, n = rng.normal(size=3), rng.normal(size=3) * rng.choice([0.0, 1.0]), _unit(rng.normal(size=3))
        d = rng.uniform(0.01, 2.0)
        f = moving_gyroscopic_term(v, u, n, d, 3.0, 0.5, 1.0, axis)
        assert abs(f @ v) <= 1e-12 * max(1.0, np.linalg.norm(f) * np.linalg.norm(v))     # ẋᵀΓẋ = 0
        if not u.any():
            np.testing.assert_array_equal(f, gyroscopic_term(v, n, d, 3.0, 0.5, 1.0))
        else:
            # magnitude of eq. (7) with a unit axis: k_g v_max ‖ẋ‖ / d
            assert np.linalg.norm(f) == pytest.approx(3.0 * 0.5 * np.linalg.norm(v) / d, rel=1e-9)


def test_relative_axis_turns_the_relative_velocity_away_and_both_vehicles_agree():
    """Each vehicle's force changes r = ẋ_i − ẋ_j along w (away from n, normal to r); the
    rule is odd in (n, r), so vehicle j's force (seen in r) helps in the same direction."""
    rng = np.random.default_rng(5)
    for _ in range(500):
        vi, vj, n = rng.normal(size=3), rng.normal(size=3), _unit(rng.normal(size=3))
        r = vi - vj
        if n @ r <= 0:
            continue
        m = n - (n @ _unit(r)) * _unit(r)
        w = -_unit(m)
        fi = moving_gyroscopic_term(vi, vj, n, 0.5, 1.0, 1.0, 1.0, AXIS_RELATIVE)
        fj = moving_gyroscopic_term(vj, vi, -n, 0.5, 1.0, 1.0, 1.0, AXIS_RELATIVE)
        assert fi @ w >= -1e-12 and -fj @ w >= -1e-12       # d r/dt = f_i/m − f_j/m
        assert (fi - fj) @ w > 0.0


def test_activation_uses_the_relative_velocity():
    n = np.array([[-1.0, 0.0, 0.0]])           # the other vehicle is behind, 0.3 m away

    def force(v, u):
        return moving_gyroscopic_sum(np.array(v, float), n, np.array([0.3]), np.array([u], float),
                                     np.array([True]), 1, 3.0, 0.5, 0.5, 0, 0.5, 0.5, AXIS_RELATIVE)

    # moving away from it (nᵀẋ_i < 0), but it closes in faster: approaching, the term acts
    f, w = force([0.2, 0.0, 0.0], [0.5, 0.0, 0.0])
    assert w == 1.0 and np.linalg.norm(f) > 0.5
    # flying in formation (r = 0): nothing to avoid; the paper's rule alone would not act either
    f, w = force([0.2, 0.0, 0.0], [0.2, 0.0, 0.0])
    assert w == 0.0 and not f.any()
    # it falls behind: not approaching
    f, w = force([0.2, 0.0, 0.0], [0.1, 0.0, 0.0])
    assert w == 0.0 and not f.any()


# --------------------------------------------------------------------------- pairs of vehicles

def _pair(axis, shape=None, L=3.0, duration=40.0, profile="paper"):
    d = _unit(axis)
    c = SAT.default_controller(profile)
    a = VehicleSpec(name="a", params=SAT, goal=Goal(L * d, np.eye(3), 0.01), position=-L * d, shape=shape, controller=c)
    b = VehicleSpec(name="b", params=SAT, goal=Goal(-L * d, np.eye(3), 0.01), position=L * d, shape=shape, controller=c)
    return Scenario(name="head-on", vehicles=[a, b], duration=duration, dt=0.01)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 0, 1], [0.3, -0.5, 0.8]])
@pytest.mark.parametrize("shape", [None, Sphere(0.2), hexagonal_prism(0.3, 0.1)], ids=["box", "sphere", "hexagon"])
def test_symmetric_head_on_pairs_do_not_deadlock(axis, shape):
    r = simulate(_pair(axis, shape))
    m = r.metrics
    assert not m["collided"]
    for v in m["vehicles"]:
        assert v["time_to_goal_s"] is not None and v["time_to_goal_s"] < 25.0
        assert v["final_position_error_m"] < 1e-3
        assert v["min_clearance_m"] > 0.15
    # the head-on rule is odd: the pair stays point-symmetric about the origin …
    np.testing.assert_allclose(r.position[:, 0], -r.position[:, 1], atol=1e-9)
    # … and they turned (each passes the other more than a metre off the line)
    d = _unit(axis)
    lateral = r.position[:, 0] - (r.position[:, 0] @ d)[:, None] * d
    assert np.linalg.norm(lateral, axis=1).max() > 1.0


def test_vehicle_stopped_at_its_slot_is_not_pushed_by_a_passing_vehicle():
    """A rests at its goal; B's straight path goes right through it. The gyroscopic term is
    ⟂ ẋ_A and zero at rest, so nothing moves A; B steers around."""
    a = VehicleSpec(name="a", params=SAT, goal=Goal([0, 0, 0], np.eye(3), 0.01), position=[0, 0, 0])
    b = VehicleSpec(name="b", params=SAT, goal=Goal([4.0, 0.05, 0], np.eye(3), 0.01), position=[-4.0, 0.0, 0])
    r = simulate(Scenario(name="pass", vehicles=[a, b], duration=60.0, dt=0.01))
    va, vb = r.metrics["vehicles"]
    assert np.abs(r.position[:, 0]).max() == 0.0
    assert not r.metrics["collided"] and vb["min_clearance_m"] > 0.2
    assert vb["final_position_error_m"] < 1e-4 and va["final_position_error_m"] == 0.0
    # still drifting by 3 mm/s when B passes: the no-work property bounds A's excursion by its
    # own energy, ‖e‖ ≤ v0 √(m / k_x), whatever B does
    v0 = 0.003
    a2 = VehicleSpec(name="a", params=SAT, goal=Goal([0, 0, 0], np.eye(3), 0.01), position=[0, 0, 0],
                     velocity=[0.0, v0, 0.0])
    r2 = simulate(Scenario(name="pass", vehicles=[a2, b], duration=60.0, dt=0.01))
    bound = v0 * math.sqrt(SAT.mass / SAT.default_controller().k_x)
    assert np.linalg.norm(r2.position[:, 0], axis=1).max() <= bound + 1e-6
    assert bound < 0.01


def test_results_do_not_depend_on_the_order_vehicles_are_listed():
    base = tomllib.loads(load_scenario_text("paper-fleet"))
    base["duration"] = 60.0
    rng = np.random.default_rng(0)
    perm = rng.permutation(len(base["vehicles"]))
    shuffled = dict(base, vehicles=[base["vehicles"][i] for i in perm])
    a = simulate(scenario_from_dict(base))
    b = simulate(scenario_from_dict(shuffled))
    names = a.vehicle_names
    for k, name in enumerate(b.vehicle_names):
        i = names.index(name)
        np.testing.assert_array_equal(a.position[:, i], b.position[:, k])
        np.testing.assert_array_equal(a.rotation[:, i], b.rotation[:, k])
        np.testing.assert_array_equal(a.clearance[:, i], b.clearance[:, k])
        assert a.metrics["vehicles"][i] == b.metrics["vehicles"][k]
    assert max(v["avoidance_active_fraction"] for v in a.metrics["vehicles"]) > 0.0
    # The simulator runs vehicles sorted by name, so the listing order cannot matter at all.
    # The loop itself does not depend on its internal order either: renaming the vehicles so
    # that the internal order is reversed changes the trajectories by round-off only.
    ren = dict(base, vehicles=[dict(v, name=f"{chr(ord('z') - k)}-{v['name']}") for k, v in enumerate(base["vehicles"])])
    c = simulate(scenario_from_dict(ren))
    assert np.abs(a.position - c.position).max() < 1e-7


def load_scenario_text(name):
    return scenario_source(name)[0]


# --------------------------------------------------------------------------- latching

TWO_SEGMENTS = """
name = "two"
duration = 100.0
dt = 0.01
[[vehicles]]
name = "a"
model = "satellite"
position = [0.3, -2.0, 0.0]
attitude = [0.5, 0.5, 0.5, 0.5]
goal = { position = [0.0, -0.259807621, 0.0], attitude = [1.0, 0.0, 0.0, 0.0], tolerance = 0.01 }
shape = { type = "hexagonal_prism", circumradius = 0.3, thickness = 0.1 }
controller = { k_g = 3.0, v_max = 0.5, detection_range = 0.5 }
[[vehicles]]
name = "b"
model = "satellite"
position = [-0.2, 2.0, 0.1]
goal = { position = [0.0, 0.259807621, 0.0], attitude = [0.866025404, 0.0, 0.0, 0.5], tolerance = 0.01 }
shape = { type = "hexagonal_prism", circumradius = 0.3, thickness = 0.1 }
controller = { k_g = 3.0, v_max = 0.5, detection_range = 0.5 }
"""
LATCHING = """
[latching]
capture_distance = 0.4
approach_speed = 0.07
cruise_speed = 0.1
"""


def test_two_adjacent_segments_need_latching_to_touch():
    # without latching, avoidance keeps the gap open: neither reaches a slot that touches the other
    free = simulate(loads_scenario(TWO_SEGMENTS)).metrics
    for v in free["vehicles"]:
        assert v["final_position_error_m"] > 0.01 and v["min_clearance_m"] > 0.02
        assert "latched_time_s" not in v
    lat = simulate(loads_scenario(TWO_SEGMENTS + LATCHING))
    m = lat.metrics
    assert not m["collided"]
    for v in m["vehicles"]:
        assert v["latched"] and 0.0 < v["capture_time_s"] < v["latched_time_s"] < 40.0
        assert v["final_position_error_m"] < 1e-6 and v["final_attitude_error_deg"] < 1e-3
        assert v["latch_speed_m_s"] < 0.07
        assert -1e-6 <= v["latching_contact_min_clearance_m"] <= 1e-3    # touching, not overlapping
    assert m["fleet"]["latched_count"] == 2
    # the phase series: free, then latching, then latched, never back
    ph = lat.latch_phase[:, 0].astype(int)
    assert ph[0] == 0 and ph[-1] == 2 and np.all(np.diff(ph) >= 0)


def test_paper_fleet_meets_its_numbers(tmp_path):
    r = simulate(load_scenario("paper-fleet"))
    m = r.metrics
    assert not m["collided"] and m["fleet"]["latched_count"] == 7
    by = {v["name"]: v for v in m["vehicles"]}
    for v in m["vehicles"]:
        assert v["final_position_error_m"] < 0.01 and v["final_attitude_error_deg"] < 1.0   # Fig. 3's claim
        assert v["final_position_error_m"] < 1e-6                                            # measured
        assert v["latched"] and v["latched_time_s"] < 100.0
        assert v["min_clearance_before_latching_m"] > 0.15
        assert v["latching_contact_min_clearance_m"] >= -1e-6
        assert v["latch_speed_m_s"] < 0.07
    # inside out: the centre latches before any ring segment starts latching
    assert all(by["centre"]["latched_time_s"] < v["capture_time_s"] for n, v in by.items() if n != "centre")
    # V is non-increasing except when a ring segment's target moves from its staging point to its slot
    t_centre = by["centre"]["latched_time_s"]
    dV = np.diff(r.lyapunov, axis=0)
    jump = np.abs(r.t[1:] - t_centre) < 0.015
    assert dV[~jump].max() < 1e-8
    # metrics.json and trajectory.npz carry the latching record
    r.save(tmp_path)
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["fleet"]["latched_count"] == 7
    assert all(v["latched_time_s"] is not None for v in saved["vehicles"])
    with np.load(tmp_path / "trajectory.npz") as z:
        assert z["latch_phase"].shape == r.clearance.shape and z["latch_phase"][-1].tolist() == [2] * 7


def test_fleet_swap_every_path_crosses_without_collision():
    s = load_scenario("fleet-swap")
    starts = np.array([v.position for v in s.vehicles])
    goals = np.array([v.goal.position for v in s.vehicles])
    np.testing.assert_allclose(goals, -starts)              # through the centre
    m = simulate(s).metrics
    assert not m["collided"]
    assert m["fleet"]["reached_count"] == 12 and m["fleet"]["last_time_to_goal_s"] < 35.0
    assert m["fleet"]["min_clearance_m"] > 0.3
    assert m["fleet"]["max_final_position_error_m"] < 1e-5
    assert all(v["max_lyapunov_increase"] < 1e-8 for v in m["vehicles"])   # V non-increasing per vehicle
    assert all(v["avoidance_active_fraction"] > 0.0 for v in m["vehicles"])


# --------------------------------------------------------------------------- the generator

FLEET = """
name = "gen"
duration = 1.0
[fleet]
count = {count}
model = "satellite"
seed = {seed}
shape = {{ type = "hexagonal_prism", circumradius = 0.3, thickness = 0.1 }}
start = {{ kind = "random_box", size = [6.0, 6.0, 6.0], min_gap = 0.4 }}
formation = "hexagonal_mirror"
[[obstacles]]
type = "sphere"
radius = 1.0
position = [2.0, 2.0, 2.0]
"""


def test_generator_is_deterministic_and_starts_do_not_overlap():
    a = loads_scenario(FLEET.format(count=19, seed=4))
    b = loads_scenario(FLEET.format(count=19, seed=4))
    c = loads_scenario(FLEET.format(count=19, seed=5))
    pa = np.array([v.position for v in a.vehicles])
    np.testing.assert_array_equal(pa, [v.position for v in b.vehicles])
    np.testing.assert_array_equal([v.attitude for v in a.vehicles], [v.attitude for v in b.vehicles])
    assert np.abs(pa - np.array([v.position for v in c.vehicles])).max() > 0.1
    r = a.vehicles[0].shape.bounding_radius
    gaps = np.linalg.norm(pa[:, None] - pa[None], axis=2) - 2 * r + np.eye(19) * 1e9
    assert gaps.min() >= 0.4
    assert (np.linalg.norm(pa - [2.0, 2.0, 2.0], axis=1) - r - 1.0).min() >= 0.4
    assert np.abs(pa).max() <= 3.0
    assert [v.name for v in a.vehicles] == [f"v{k:02d}" for k in range(19)]


def test_hexagonal_mirror_formation_touches_flat_face_to_flat_face():
    from gyroavoid.geometry.proximity import Proximity
    s = loads_scenario(FLEET.format(count=19, seed=1))
    g = np.array([v.goal.position for v in s.vehicles])
    R = np.array([v.goal.attitude for v in s.vehicles])
    d = np.linalg.norm(g[:, None] - g[None], axis=2)
    near = (d > 1e-9) & (d < 0.6)
    np.testing.assert_allclose(d[near], math.sqrt(3) * 0.3, rtol=1e-12)      # √3 × circumradius
    assert near.sum() == 2 * 42                                             # 19 cells of a hexagon: 42 contacts
    q = Proximity(s.vehicles[0].shape, s.vehicles[0].shape)
    for i, j in zip(*np.nonzero(np.triu(near))):
        assert abs(q.query_arrays(R[i], g[i], R[j], g[j])[0]) < 1e-9         # gap 0 at the slots
    # each slot is turned by a multiple of 60° about the mirror normal
    for Ri in R:
        ang = math.degrees(math.atan2(Ri[1, 0], Ri[0, 0])) % 60.0
        assert min(ang, 60.0 - ang) < 1e-9 and abs(Ri[2, 2] - 1.0) < 1e-12


def test_other_formations_and_starts():
    s = loads_scenario("""
        name = "g"
        [fleet]
        count = 10
        model = "satellite"
        start = { kind = "grid", spacing = 1.0, dims = [5, 2, 1], attitude = "identity" }
        formation = { kind = "sphere_shell", radius = 4.0, center = [0.0, 0.0, 10.0] }
        assignment = "index"
    """)
    p = np.array([v.position for v in s.vehicles])
    g = np.array([v.goal.position for v in s.vehicles])
    assert np.allclose(p[:, 2], 0.0) and sorted(set(np.round(p[:, 0], 9))) == [-2.0, -1.0, 0.0, 1.0, 2.0]
    np.testing.assert_allclose(np.linalg.norm(g - [0, 0, 10.0], axis=1), 4.0)
    assert all(np.array_equal(v.attitude, np.eye(3)) for v in s.vehicles)
    shell = loads_scenario("""
        name = "g"
        [fleet]
        count = 30
        model = "satellite"
        start = { kind = "sphere_shell", radius = 5.0 }
        formation = { kind = "grid", spacing = 0.8 }
    """)
    assert len(shell.vehicles) == 30


@pytest.mark.parametrize("patch, path, words", [
    ({"count": 0}, "fleet.count", "integer >= 1"),
    ({"count": 2.5}, "fleet.count", "must be an integer"),
    ({"model": "rocket"}, "fleet.model", "unknown model"),
    ({"colour": "red"}, "fleet.colour", "unknown key"),
    ({"start": {"kind": "cube"}}, "fleet.start.kind", "unknown kind"),
    ({"start": {"kind": "random_box"}}, "fleet.start.size", "needs size"),
    ({"start": {"kind": "random_box", "size": [1.0, -1.0, 1.0]}}, "fleet.start.size[1]", "> 0"),
    ({"start": {"kind": "random_box", "size": [1.0, 1.0, 1.0]}}, "fleet.start.size", "could not place"),
    ({"start": {"kind": "random_box", "size": [9.0, 9.0, 9.0], "radius": 2.0}}, "fleet.start.radius", "unknown key"),
    ({"start": {"kind": "sphere_shell", "radius": 0.5}}, "fleet.start.radius", "min_gap"),
    ({"start": {"kind": "grid", "spacing": 2.0, "dims": [2, 2, 1]}}, "fleet.start.dims", "fewer than count"),
    ({"start": {"kind": "grid", "spacing": 2.0, "attitude": "up"}}, "fleet.start.attitude", "random"),
    ({"start": {"kind": "grid", "spacing": 2.0, "min_gap": -1.0}}, "fleet.start.min_gap", ">= 0"),
    ({"formation": "circle"}, "fleet.formation", "unknown formation"),
    ({"formation": {"kind": "grid"}}, "fleet.formation.spacing", "missing"),
    ({"formation": {"kind": "hexagonal_mirror", "spacing": 0.4}}, "fleet.formation", "overlap"),
    ({"formation": {"kind": "hexagonal_mirror", "normal": [0.0, 0.0, 0.0]}}, "fleet.formation.normal", "non-zero"),
    ({"assignment": "random"}, "fleet.assignment", "optimal"),
    ({"controller": {"k_g": -1.0}}, "fleet.controller.k_g", ">= 0"),
    ({"params": {"mass": 0.0}}, "fleet.params.mass", "> 0"),
    ({"shape": {"type": "hexagonal_prism", "circumradius": 0.3}}, "fleet.shape.thickness", "missing"),
    ({"name": "v 1"}, "fleet.name", "letters, digits"),
])
def test_generator_validation_errors_name_the_field(patch, path, words):
    data = {"name": "bad", "fleet": {"count": 7, "model": "satellite", "seed": 1,
                                     "shape": {"type": "hexagonal_prism", "circumradius": 0.3, "thickness": 0.1},
                                     "start": {"kind": "grid", "spacing": 2.0}, "formation": "hexagonal_mirror"}}
    data["fleet"].update(patch)
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(data)
    assert err.value.path == path, str(err.value)
    assert words in err.value.problem
    assert "\n" not in str(err.value)


def test_fleet_and_latching_validation():
    with pytest.raises(ScenarioError, match=r"^latching\.tolerance: must be below capture_distance"):
        loads_scenario(TWO_SEGMENTS + "[latching]\ncapture_distance = 0.1\ntolerance = 0.2\n")
    with pytest.raises(ScenarioError, match=r"^latching\.speed: unknown key"):
        loads_scenario(TWO_SEGMENTS + "[latching]\nspeed = 0.1\n")
    with pytest.raises(ScenarioError, match=r"^latching\.cruise_speed: must be a finite number >= 0"):
        loads_scenario(TWO_SEGMENTS + "[latching]\ncruise_speed = -0.1\n")
    overlap = TWO_SEGMENTS.replace("[0.0, 0.259807621, 0.0]", "[0.0, 0.2, 0.0]")
    loads_scenario(overlap)   # without latching, overlapping goals are the user's business
    with pytest.raises(ScenarioError, match=r"^vehicles\[1\]\.goal\.position: the slot of 'b' overlaps"):
        loads_scenario(overlap + LATCHING)
    dup = FLEET.format(count=3, seed=1) + '[[vehicles]]\nname = "v1"\nmodel = "satellite"\nposition = [9.0, 9.0, 9.0]\n' \
        'goal = { position = [9.0, 9.0, 9.0] }\n'
    with pytest.raises(ScenarioError, match=r"^fleet\.name: generated vehicle name 'v1' is also vehicles\[0\]\.name"):
        loads_scenario(dup)
    with pytest.raises(ScenarioError, match=r"^vehicles: missing; add at least one \[\[vehicles\]\] table"):
        loads_scenario('name = "x"\n')


# --------------------------------------------------------------------------- big fleets

def test_two_hundred_vehicles_are_summarised():
    s = loads_scenario("""
        name = "big"
        duration = 0.5
        dt = 0.01
        [fleet]
        count = 200
        model = "satellite"
        seed = 1
        shape = { type = "sphere", radius = 0.2 }
        controller = { detection_range = 1.0 }
        start = { kind = "random_box", size = [17.0, 17.0, 17.0], min_gap = 0.3 }
        formation = { kind = "grid", spacing = 2.0 }
    """)
    r = simulate(s)
    m = r.metrics
    lines = summary_lines(m)
    assert 2 <= len(lines) <= 5
    assert lines[0].startswith("  fleet of 200: 0 collided")
    assert m["proximity"] == "compiled" and m["fleet"]["kernel_calls"] == 1   # one compiled call
    assert m["fleet"]["max_vehicle_pairs"] >= 1
    seven = simulate(dataclasses.replace(load_scenario("paper-fleet"), duration=1.0))
    lines7 = summary_lines(seven.metrics)
    assert len(lines7) == 8 and lines7[0].startswith("  centre: collided no, min clearance before latching")
