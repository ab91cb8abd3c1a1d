"""Runs of one scene executed together (campaign/executors.py groups, runner.iter_runs):
the scene's obstacles are placed once (generators.Placements), and every scene and every row is
exactly what the run alone gives."""
from __future__ import annotations

import json

import numpy as np
import pytest

from gyroavoid.campaign.executors import _groups
from gyroavoid.campaign.runner import execute_run, execute_runs, scene_group_key
from gyroavoid.campaign.spec import loads_campaign
from gyroavoid.scenarios import generators
from gyroavoid.scenarios.generators import Placements, generate
from gyroavoid.simulation.scene_io import describe_scenario, scene_to_dict


def _text(scene) -> str:
    """Everything a generated scene holds, as exact text (floats by repr through JSON)."""
    sc = scene.scenario
    v = sc.vehicles[0]
    return json.dumps({"scene": scene_to_dict(describe_scenario(sc)), "params": scene.params,
                       "density": scene.density, "per_m3": scene.obstacles_per_m3,
                       "controller": repr(v.controller), "reference": repr(v.reference),
                       "appears": [o.appears_at for o in sc.obstacles], "duration": sc.duration,
                       "lo": scene.corridor_lo.tolist(), "hi": scene.corridor_hi.tolist()},
                      sort_keys=True, default=repr)


# (kind, model, generator parameters): every generator, with the controller-dependent start
# clearance (detect_in_time) on for one corridor kind
CASES = [
    ("sphere-field", "quadrotor", {"count": 12}),
    ("sphere-field", "quadrotor", {"count": 12, "detect_in_time": True}),
    ("cylinder-forest", "quadrotor", {"count": 10}),
    ("cylinder-forest", "satellite", {"count": 8}),
    ("boxes", "satellite", {"count": 8}),
    ("mixed", "quadrotor", {"count": 8}),
    ("popup", "quadrotor", {"count": 2}),
    ("trap", "quadrotor", {}),
    ("approach", "satellite", {"obstacle": "either"}),
    ("mesh-trap", "quadrotor", {}),
]
CONTROLLERS = [{}, {"type": "apf"}, {"type": "cbf"}, {"detection_range": 1.7}, {}, {"detection_range": 0.9}]


@pytest.mark.parametrize("kind,model,params", CASES)
def test_a_scene_placed_once_is_the_scene_placed_alone(kind, model, params):
    for seed in (0, 5):
        shared = Placements()
        for ctrl in CONTROLLERS:
            alone = generate(kind, seed, model, controller=ctrl, **params)
            again = generate(kind, seed, model, controller=ctrl, placements=shared, **params)
            assert _text(again) == _text(alone), (kind, seed, ctrl)


def test_the_second_method_of_a_scene_places_nothing(monkeypatch):
    """The point of it: after the first controller, a scene's obstacles come from the memo
    (no placement test at all), and a controller that changes the start's clearance is placed
    anew, not taken from the memo."""
    calls = []
    real = generators._Builder.fits

    def counted(self, shape, pose):
        calls.append(1)
        return real(self, shape, pose)

    monkeypatch.setattr(generators._Builder, "fits", counted)
    shared = Placements()
    args = ("sphere-field", 3, "quadrotor")
    kw = {"count": 12, "detect_in_time": True}
    generate(*args, controller={}, placements=shared, **kw)
    first = len(calls)
    assert first >= 12
    generate(*args, controller={"type": "apf"}, placements=shared, **kw)
    generate(*args, controller={"type": "cbf"}, placements=shared, **kw)
    assert len(calls) == first                      # remembered: same detection range
    generate(*args, controller={"detection_range": 1.9}, placements=shared, **kw)
    assert len(calls) > first                       # another start clearance: placed again


def test_a_scene_from_a_generator_object_is_not_remembered():
    shared = Placements()
    a = generate("sphere-field", np.random.default_rng(4), "quadrotor", placements=shared, count=6)
    b = generate("sphere-field", np.random.default_rng(4), "quadrotor", count=6)
    assert _text(a) == _text(b)
    assert shared.scenes == {}


CAMPAIGN = """
name = "groups"
model = "quadrotor"
methods = ["gyroscopic", "apf", "cbf"]
seeds = 2
[[scenes]]
kind = "sphere-field"
count = 8
duration = 6.0
[[scenes]]
kind = "mixed"
count = 5
duration = 6.0
[controller]
detection_range = { grid = [1.0, 1.4] }
"""


def test_rows_of_a_group_are_the_rows_of_its_runs_alone():
    spec = loads_campaign(CAMPAIGN)
    runs = list(spec.runs)
    keys = [scene_group_key(r) for r in runs]
    assert len(set(keys)) == 4 and len(runs) == 24      # 2 kinds x 2 seeds; 3 methods x 2 ranges each
    assert [len(g) for g in _groups(runs)] == [6, 6, 6, 6]   # a scene's runs are consecutive: one task each
    grouped = execute_runs(runs)
    for run, row in zip(runs, grouped):
        alone = execute_run(run)
        assert row["status"] != "error", row["error"]
        for k in alone:
            if k != "wall_time_s":
                assert row[k] == alone[k], (run.kind, run.seed, run.method, k)


def test_the_memo_of_a_scene_is_the_generating_call_s_only():
    """generate() hands its memo to the builder through a context variable, reset when it returns
    or raises (threads generating at once, as Dask workers do, each see their own)."""
    shared = Placements()
    generate("sphere-field", 1, "quadrotor", placements=shared, count=4)
    assert generators._active.get() is None
    with pytest.raises(ValueError, match="count"):
        generate("sphere-field", 1, "quadrotor", placements=shared, count=-1)
    assert generators._active.get() is None
    import concurrent.futures as cf

    def build(radius):
        own = Placements()
        return [_text(generate("sphere-field", 2, "quadrotor", controller=c, placements=own, count=10,
                               radius=radius)) for c in CONTROLLERS[:3]]

    with cf.ThreadPoolExecutor(4) as ex:
        got = list(ex.map(build, [[0.2, 0.3], [0.4, 0.6]] * 4))
    for radius, texts in zip([[0.2, 0.3], [0.4, 0.6]] * 4, got):
        assert texts == [_text(generate("sphere-field", 2, "quadrotor", controller=c, count=10, radius=radius))
                         for c in CONTROLLERS[:3]]
