"""Campaigns over control bounds and sensing (issue 8): the [params], [sensor] and [guarantee]
tables and per-entry overrides of a campaign spec, expressions, run identity, the "approach"
scene generator's geometry, and the small built-in bounds-sensing campaign end to end, with the
report grouped by its axes."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from gyroavoid.campaign import load_campaign, loads_campaign, read_rows, run_campaign
from gyroavoid.campaign.report import axes_markdown, axes_summary, flat_config, summarize, write_report
from gyroavoid.cli import main
from gyroavoid.control.guarantee import max_speed_for
from gyroavoid.errors import ScenarioError
from gyroavoid.geometry.proximity import proximity
from gyroavoid.geometry.shapes import Pose, Sphere
from gyroavoid.scenarios.generators import generate

SPEC = """
name = "bounds-test"
model = "satellite"
methods = ["gyroscopic"]
seeds = 3

[params]
thrust_max = 0.5

[controller]
detection_range = 1.0
gyro_force_limit = { expr = "0.8 * params.thrust_max" }

[guarantee]
enabled = { grid = [false, true] }
a_max = { expr = "0.5 * params.thrust_max / params.mass" }
d_safe = 0.1

[[scenes]]
kind = "approach"
label = "thrust"
obstacle = "either"
[scenes.params]
thrust_max = { grid = [0.2, 0.5] }

[[scenes]]
kind = "approach"
label = "noise"
obstacle = "either"
[scenes.sensor]
noise_std = { grid = [[0.0, 0.0], [0.1, 0.0]] }
"""


# ----------------------------------------------------------------------------- spec


def test_vehicle_tables_expand_resolve_and_label():
    spec = loads_campaign(SPEC)
    # 2 entries x 2 values x guarantee off/on x 3 seeds
    assert len(spec.runs) == 2 * 2 * 2 * 3
    assert spec.n_scenes == 3                 # the same approaches in every entry and cell
    by = {}
    for r in spec.runs:
        by.setdefault((r.label, json.dumps(dict(r.axes), sort_keys=True)), []).append(r)
    assert len(by) == 8 and all(len(v) == 3 for v in by.values())
    for r in spec.runs:
        T = r.vehicle["params"]["thrust_max"]
        assert r.controller["gyro_force_limit"] == pytest.approx(0.8 * T)     # expression per cell
        assert set(r.axes) == ({"params.thrust_max", "guarantee.enabled"} if r.label == "thrust"
                               else {"sensor.noise_std", "guarantee.enabled"})
        if r.axes["guarantee.enabled"]:
            assert r.vehicle["guarantee"] == {"a_max": pytest.approx(0.5 * T / 5.0), "d_safe": 0.1}
        else:
            assert r.vehicle["guarantee"] is None    # disabled: its fields are dropped
        if r.label == "noise":
            assert r.vehicle["params"] == {"thrust_max": 0.5}
            assert r.vehicle["sensor"]["noise_std"] == r.axes["sensor.noise_std"]
        else:
            assert "sensor" not in r.vehicle
    kw = next(r for r in spec.runs if r.label == "noise").generator_kwargs()
    assert set(kw) >= {"controller", "vehicle_params", "sensor", "obstacle"}


def test_hashes_differ_per_axis_value_and_are_stable():
    spec = loads_campaign(SPEC)
    assert len({r.hash for r in spec.runs}) == len(spec.runs)
    assert [r.hash for r in loads_campaign(SPEC).runs] == [r.hash for r in spec.runs]
    # one value changed → every run that uses it gets a new hash, the others keep theirs
    for old, new in [("d_safe = 0.1", "d_safe = 0.12"), ("[0.1, 0.0]]", "[0.2, 0.0]]"),
                     ("[0.2, 0.5]", "[0.3, 0.5]"), ('"0.8 * params', '"0.7 * params')]:
        other = {r.hash for r in loads_campaign(SPEC.replace(old, new)).runs}
        changed = {r.hash for r in spec.runs} - other
        if old.startswith('"0.8'):      # gyro_force_limit's expression: every run uses it
            assert len(changed) == len(spec.runs), old
        else:
            assert 0 < len(changed) < len(spec.runs), old
    # the label is part of the identity: the nominal cell of both entries runs in each
    nominal = [r for r in spec.runs if r.vehicle["params"] == {"thrust_max": 0.5}
               and not r.axes["guarantee.enabled"] and r.axes.get("sensor.noise_std", [0, 0]) == [0.0, 0.0]]
    assert {r.label for r in nominal} == {"thrust", "noise"} and len({r.hash for r in nominal}) == len(nominal)
    # a campaign without vehicle tables has no vehicle key in its identity (the digest of the
    # model's default gains is in every run's, campaign/spec.py defaults_digest)
    plain = loads_campaign('name = "p"\nmodel = "satellite"\nmethods = ["gyroscopic"]\n[[scenes]]\nkind = "trap"\n')
    assert set(plain.runs[0].identity()) == {"model", "scene", "seed", "method", "controller", "status", "version",
                                             "defaults"}


@pytest.mark.parametrize("patch, message", [
    (("thrust_max = 0.5\n", "thrust_mux = 0.5\n"), "params.thrust_mux: unknown params field for model 'satellite'"),
    (("[0.2, 0.5]", "[0.2, -0.5]"), "scenes[0].params.thrust_max: must"),
    (("d_safe = 0.1", "d_safe = 0.1\nspeeed = 1.0"), "guarantee.speeed: unknown guarantee field"),
    (("d_safe = 0.1", "d_safe = -0.1"), "guarantee.d_safe: must be a finite number >= 0"),
    (('a_max = { expr = "0.5 * params.thrust_max / params.mass" }\n', ""), "guarantee.a_max: missing"),
    (("enabled = { grid = [false, true] }", "enabled = { grid = [0, 1] }"), "guarantee.enabled: must be true, false"),
    (("noise_std = { grid", "noise_sd = { grid"), "scenes[1].sensor.noise_sd: unknown sensor field"),
    (("[0.1, 0.0]]", "[-0.1, 0.0]]"), "scenes[1].sensor.noise_std"),
    (("0.5 * params.thrust_max / params.mass", "0.5 * params.thrust_max /"), "guarantee.a_max: expr"),
    (("0.5 * params.thrust_max / params.mass", "0.5 * thrust_max"), "unknown name 'thrust_max'"),
    (("0.8 * params.thrust_max", "0.8 * sensor.range"), "controller can refer to scene.X, params.X"),
    (("0.8 * params.thrust_max", "0.8 * params.thrust"), "controller.gyro_force_limit: expr"),
    (("0.8 * params.thrust_max", "__import__('os')"), "can be called"),
    (("0.8 * params.thrust_max", "0.8 * scene.speed"), "scene.speed is not known"),
    (("0.8 * params.thrust_max", "0.5 * params.thrust_max / 0"), "ZeroDivisionError"),
    (("0.8 * params.thrust_max", "0.4 * params.thrust_max"), "controller.gyro_force_limit: must exceed mass * a_max"),
    (('obstacle = "either"\n[scenes.params]', 'obstacle = "cube"\n[scenes.params]'), "scenes[0].obstacle: must be one of"),
    (('label = "thrust"', 'label = 3'), "scenes[0].label: must be a non-empty string"),
    (('kind = "approach"\nlabel = "noise"\nobstacle = "either"', 'kind = "trap"\nlabel = "noise"'),
     "guarantee.speed: missing"),
    (("d_safe = 0.1", "d_safe = 0.1\nsolve_for = \"speed\"\nspeed = 0.2"), None),
    (('[scenes.sensor]', '[scenes.guarantee]\nsolve_for = "speed"\n[scenes.controller]\ndetection_range = 0.1\n'
                         '[scenes.sensor]'), "scenes[1].controller.detection_range: 0.1 m leaves no room"),
    (('[scenes.sensor]', '[scenes.sensor]\nrange = 1.1'), "scenes[1].sensor.range: 1.1 m is below the detection range"),
    (('[scenes.sensor]', '[scenes.frobnicate]\nx = 1\n[scenes.sensor]'), "scenes[1].frobnicate: unknown value table"),
])
def test_bad_input_is_one_line_naming_the_field(patch, message):
    text = SPEC.replace(*patch)
    assert text != SPEC
    if message is None:                      # a valid variant (speed solved by the approach generator)
        loads_campaign(text)
        return
    with pytest.raises(ScenarioError) as err:
        loads_campaign(text, "x.toml")
    assert message in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_cli_exits_2_on_a_bad_vehicle_table(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(SPEC.replace("[0.2, 0.5]", "[0.2, -0.5]"))
    assert main(["campaign", str(bad), "--db", str(tmp_path / "x.sqlite"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("gyroavoid: error: ") and "scenes[0].params.thrust_max" in err[0]
    assert not (tmp_path / "x.sqlite").exists()


def test_builtin_bounds_campaign_size():
    spec = load_campaign("bounds-sensing-satellite")
    assert len(spec.runs) == (4 + 4 + 8) * 2 * 100
    assert spec.n_scenes == 100
    labels = {r.label for r in spec.runs}
    assert labels == {"1 thrust", "2 range", "3 noise"}
    small = load_campaign("bounds-sensing-satellite-small")
    assert len(small.runs) == (2 + 2 + 2) * 2 * 8


# ----------------------------------------------------------------------------- the approach generator

def _clearance(v, o, at=None):
    p = v.position if at is None else at
    return proximity(v.shape, Pose(p, v.attitude), o.shape, Pose(o.position, o.attitude)).distance


@pytest.mark.parametrize("model", ["satellite", "quadrotor"])
def test_approach_geometry(model):
    walls = spheres = head_on = 0
    for seed in range(40):
        for ctrl, guarantee, sensor in [({"detection_range": 1.0}, None, None),
                                        ({"detection_range": 0.5}, None, {"range": 1.5}),
                                        ({"detection_range": 1.0, "gyro_force_limit": 0.8},
                                         {"a_max": 0.05 if model == "satellite" else 0.5, "d_safe": 0.1}, None)]:
            if model == "quadrotor" and guarantee:
                ctrl = dict(ctrl, gyro_force_limit=1.5)
            scene = generate("approach", seed, model, controller=ctrl, guarantee=guarantee, sensor=sensor,
                             obstacle="either")
            sc, p = scene.scenario, scene.params
            v, (o,) = sc.vehicles[0], sc.obstacles
            R = v.controller.detection_range
            sensing = max(R, sensor["range"]) if sensor else R
            if guarantee:
                assert R > 1.0 or model == "quadrotor"          # the derived range replaced the given one
            # start outside the obstacle and outside the sensing range (+ free margin): free flight
            assert _clearance(v, o) >= sensing + p["free_margin"] - 1e-9
            # goal behind the obstacle, clear of it
            assert _clearance(v, o, v.goal.position) >= p["goal_gap"] - 1e-9
            d = v.velocity / np.linalg.norm(v.velocity)
            assert np.linalg.norm(v.velocity) == pytest.approx(p["speed"])
            assert np.allclose(v.attitude[:, 0], d)            # body +x (the default sensor axis) looks ahead
            g = v.goal.position - v.position
            assert np.dot(g, d) == pytest.approx(np.linalg.norm(g))   # the goal straight ahead, behind it
            if model == "quadrotor":
                assert d[2] == 0.0 and o.position[2] == 1.5 and v.goal.attitude is None
            else:
                assert np.allclose(v.goal.attitude, v.attitude)
            # the approach line meets the obstacle: without avoidance it would collide
            c = o.position - v.position
            miss = np.linalg.norm(c - np.dot(c, d) * d)
            if p["obstacle"] == "sphere":
                assert isinstance(o.shape, Sphere)
                rv = v.shape.bounding_radius
                assert miss == pytest.approx(p["impact_parameter"], abs=1e-9)
                assert miss <= 0.5 * (o.shape.radius + rv) + 1e-12
                assert 0.3 <= o.shape.radius <= (1.0 if model == "satellite" else 0.8)
            else:
                n = o.attitude[:, 0]
                assert math.degrees(math.acos(min(1.0, abs(np.dot(n, d))))) == pytest.approx(p["incidence_deg"])
                assert p["incidence_deg"] <= 60.0 + 1e-9 and miss < 1e-9
                if model == "quadrotor":
                    assert abs(n[2]) < 1e-12                   # a vertical wall
            assert sc.stop_on_collision
        walls += p["obstacle"] == "wall"
        spheres += p["obstacle"] == "sphere"
        head_on += p["head_on"]
    assert walls >= 10 and spheres >= 10 and 2 <= head_on <= 16


def test_approach_same_seed_same_geometry_whatever_the_settings():
    a = generate("approach", 7, "satellite", obstacle="either")
    b = generate("approach", 7, "satellite", obstacle="either", controller={"detection_range": 2.5},
                 vehicle_params={"thrust_max": 0.2}, sensor={"noise_std": [0.1, 0.0]})
    va, vb = a.scenario.vehicles[0], b.scenario.vehicles[0]
    oa, ob = a.scenario.obstacles[0], b.scenario.obstacles[0]
    assert oa.shape == ob.shape and np.array_equal(oa.position, ob.position) and np.array_equal(oa.attitude, ob.attitude)
    assert np.array_equal(va.attitude, vb.attitude) and np.array_equal(va.velocity, vb.velocity)
    # only the start distance differs: it is pushed back by exactly the increase of the sensing
    # range (along the approach line; a wall seen at incidence θ: by that increase / cos θ)
    def sensing(v):
        return max(v.controller.detection_range, (v.sensor.range or 0.0) if v.sensor is not None else 0.0)
    da, db = (np.linalg.norm(v.position - oa.position) for v in (va, vb))
    shift = sensing(vb) - sensing(va)
    assert shift > 0.1
    if a.params["obstacle"] == "wall":
        shift /= math.cos(math.radians(a.params["incidence_deg"]))
    assert db - da == pytest.approx(shift, abs=1e-9)
    assert vb.sensor is not None and vb.sensor.seed == 7           # the sensor's noise seed: the scene seed
    assert vb.params.thrust_max == 0.2


def test_approach_speed_solved_by_the_guarantee():
    g = {"a_max": 0.05, "d_safe": 0.1, "solve_for": "speed"}
    for R, capped in ((0.5, True), (2.0, False)):
        scene = generate("approach", 3, "satellite", obstacle="wall", speed=0.25,
                         controller={"profile": "paper", "detection_range": R, "gyro_force_limit": 0.4}, guarantee=g)
        v = scene.scenario.vehicles[0]
        expect = max_speed_for(0.05, R, 0.1, 0.0, 0.01, math.inf, v.shape.bounding_radius)
        assert np.linalg.norm(v.velocity) == pytest.approx(min(0.25, expect))
        assert (expect < 0.25) == capped
        assert v.controller.detection_range == R
    with pytest.raises(ValueError, match="guarantee.solve_for: 'speed' needs"):
        generate("trap", 0, "satellite", guarantee=dict(g, speed=0.3))


@pytest.mark.parametrize("params, message", [
    ({"offset": 1.5}, "offset: must be in [0, 1]"), ({"obstacle": "cube"}, "obstacle: must be one of"),
    ({"incidence_deg": 90.0}, "incidence_deg: must be below 90"), ({"speed": 0.0}, "speed: must be"),
    ({"radius": [0.5, 0.2]}, "radius: must be [min, max]"), ({"length": 3.0}, "length: unknown parameter"),
    ({"head_on": 2.0}, "head_on: must be a probability"),
])
def test_approach_bad_parameters(params, message):
    with pytest.raises(ValueError) as err:
        generate("approach", 0, "satellite", **params)
    assert message in str(err.value)


# ----------------------------------------------------------------------------- end to end

@pytest.fixture(scope="module")
def small_rows(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bounds")
    spec = load_campaign("bounds-sensing-satellite-small")
    db = tmp / "b.sqlite"
    summary = run_campaign(spec, db, workers=2, progress=False)
    assert summary.completed == len(spec.runs) == 96
    return db, read_rows(db)


def _cell(stats, label, **axes):
    out = [s for s in stats if s["label"] == label and all(
        (tuple(s[k]) if isinstance(s[k], (list, tuple)) else s[k]) == v for k, v in axes.items())]
    assert len(out) == 1, (label, axes)
    return out[0]


def test_small_campaign_collision_rates(small_rows):
    db, rows = small_rows
    assert all(r["status"] != "error" for r in rows)
    stats = axes_summary(rows)
    assert len(stats) == 12 and all(s["runs"] == 8 for s in stats)
    on, off = {"guarantee.enabled": True}, {"guarantee.enabled": False}
    # nominal (0.5 N, 1 m, perfect sensing): no collision, with or without the guarantee
    for g in (on, off):
        assert _cell(stats, "1 thrust", **{"params.thrust_max": 0.5}, **g)["collision_rate"] == 0.0
    assert _cell(stats, "1 thrust", **{"params.thrust_max": 0.5}, **on)["min_clearance_min_m"] >= 0.1  # >= d_safe
    # 0.1 N: the fixed 1 m range is far too short; the derived range (6.35 m) removes every collision
    weak_off = _cell(stats, "1 thrust", **{"params.thrust_max": 0.1}, **off)
    weak_on = _cell(stats, "1 thrust", **{"params.thrust_max": 0.1}, **on)
    assert weak_off["collision_rate"] >= 0.75
    assert weak_on["collision_rate"] == 0.0 and weak_on["min_clearance_min_m"] >= 0.1
    assert weak_on["detection_range_median_m"] > 5.0
    # 0.5 m of range: collisions without the guarantee; capping the speed removes them
    short_off = _cell(stats, "2 range", **{"controller.detection_range": 0.5}, **off)
    short_on = _cell(stats, "2 range", **{"controller.detection_range": 0.5}, **on)
    assert short_off["collision_rate"] >= 0.125
    assert short_on["collision_rate"] == 0.0 and short_on["min_clearance_min_m"] >= 0.1
    assert short_on["start_speed_median_m_s"] == pytest.approx(max_speed_for(0.05, 0.5, 0.1, 0.0, 0.01), rel=1e-6)
    # bearing noise (0.2 rad) randomises the turn direction of a head-on approach: the guarantee,
    # which assumes perfect sensing, does not remove those collisions
    noisy_off = _cell(stats, "3 noise", **{"sensor.noise_std": (0.0, 0.2)}, **off)
    assert noisy_off["collision_rate"] > 0.0
    assert _cell(stats, "3 noise", **{"sensor.noise_std": (0.0, 0.0)}, **on)["collision_rate"] == 0.0


def test_report_groups_by_the_axes(small_rows, tmp_path, capsys):
    db, rows = small_rows
    assert main(["report", str(db), "--out", str(tmp_path / "rep")]) == 0
    out = capsys.readouterr().out
    assert "| label | params.thrust_max | controller.detection_range | sensor.noise_std | guarantee.enabled |" in out
    assert "| 2 range | 0.5 | 0.5 | – | yes | gyroscopic | 8 |" in out
    assert (tmp_path / "rep" / "summary_axes.csv").stat().st_size > 0
    assert axes_markdown(rows) in (tmp_path / "rep" / "summary.md").read_text()
    # summarize groups by any configuration key, e.g. collision rate per guarantee setting
    by_g = {s["guarantee.enabled"]: s for s in summarize(rows, ("guarantee.enabled",))}
    assert by_g[False]["collision_rate"] > by_g[True]["collision_rate"]
    assert set(by_g[True]) >= {"saturated_fraction_mean", "success_rate", "collision_rate"}
    f = flat_config(rows[0])
    assert {"label", "params.thrust_max", "guarantee.enabled", "sensor.enabled", "generated.obstacle"} <= set(f)
    # ... or by what the generator drew: every collision of the 0.1 N cell, per obstacle kind
    kinds = summarize([r for r in rows if r["label"] == "1 thrust"], ("generated.obstacle", "params.thrust_max"))
    assert {s["generated.obstacle"] for s in kinds} == {"sphere", "wall"}
    assert sum(s["runs"] for s in kinds) == 32
    md, files = write_report(db, tmp_path / "rep2")
    assert any(p.name == "summary_axes.csv" for p in files)
