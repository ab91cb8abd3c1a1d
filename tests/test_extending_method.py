"""An avoidance method added from outside the package (issue 12): the toy "firas" method below —
Khatib's repulsion written in plain Python, with its own gains dataclass — is defined and
registered in this file only (no package file edited), read from a scenario file, flown, and
named in a campaign. Written as the built-in APF baseline's law (control/apf.py, eq. A1, classic
band 0), it must fly that baseline's trajectory exactly: the registered path hands the method the
same pairs at the same periods and applies its force where the baselines apply theirs.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

from gyroavoid.control.methods import AvoidanceMethod, method_names, register_method, unregister_method
from gyroavoid.errors import ScenarioError

D_MIN = 1e-3   # m, as control/gyroscopic.py clamps the distance in contact


# --- the whole extension: a gains dataclass, a force function and one registry line ----------

@dataclass(frozen=True)
class FirasGains:
    k_rep: float = 0.05    # N m³
    d0: float = 1.0        # m, influence distance

    def __post_init__(self):
        for name in ("k_rep", "d0"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")


def firas(gains, t, x, v, R, normals, distances):
    """f = Σ k_rep (1/d − 1/d₀)/d² (−n) over the obstacles closer than d₀ (N); weight 1 if any."""
    f = [0.0, 0.0, 0.0]
    weight = 0.0
    for n, d in zip(normals, distances):
        if d >= gains.d0:
            continue
        dc = max(float(d), D_MIN)
        mag = gains.k_rep * (1.0 / dc - 1.0 / gains.d0) / (dc * dc)
        for c in range(3):
            f[c] -= mag * float(n[c])
        weight = 1.0
    return np.array(f), weight


@pytest.fixture(autouse=True)
def registered():
    register_method(AvoidanceMethod("firas", force=firas, gains=FirasGains,
                                    description="Khatib's FIRAS repulsion, in Python"))
    yield
    unregister_method("firas")


SCENE = """
name = "firas-sphere"
duration = {duration}
dt = 0.01

[[vehicles]]
name = "q"
model = "quadrotor"
position = [0.0, 0.05, 1.0]
goal = {{ position = [5.0, 0.0, 1.0] }}
[vehicles.controller]
{controller}

[[obstacles]]
type = "sphere"
radius = 0.5
position = [2.5, 0.0, 1.0]

[[obstacles]]
type = "box"
size = [0.4, 0.4, 3.0]
position = [3.6, 0.9, 1.0]
"""


def _scene(controller: str, duration: float = 12.0):
    from gyroavoid.scenarios import loads_scenario
    return loads_scenario(SCENE.format(controller=controller, duration=duration))


def test_a_registered_method_flies_the_builtin_baseline_it_reimplements():
    from gyroavoid.simulation import simulate
    common = 'activation = "on-off"\ndetection_range = 1.2'
    apf = simulate(_scene(f'type = "apf"\napf_gain = 0.05\napf_range = 1.0\n{common}'))
    mine = simulate(_scene(f'type = "firas"\ngains = {{ k_rep = 0.05, d0 = 1.0 }}\n{common}'))
    assert mine.metrics["registered_method_calls"] == 1201      # once per period, 12 s at 100 Hz
    for field in ("position", "velocity", "rotation", "controls", "avoidance_weight", "lyapunov"):
        np.testing.assert_array_equal(getattr(mine, field), getattr(apf, field), err_msg=field)
    m, a = mine.metrics["vehicles"][0], apf.metrics["vehicles"][0]
    assert m["controller"] == "firas" and a["controller"] == "apf"
    assert m["min_clearance_m"] == a["min_clearance_m"] > 0.05
    assert 0.0 < m["avoidance_active_fraction"] == a["avoidance_active_fraction"] < 1.0


def test_the_method_has_its_own_gains_and_they_are_checked_where_they_enter():
    sc = _scene('type = "firas"\ngains = { k_rep = 0.2 }')
    g = sc.vehicles[0].controller.gains
    assert isinstance(g, FirasGains) and g == FirasGains(k_rep=0.2, d0=1.0)
    assert _scene('type = "firas"').vehicles[0].controller.gains == FirasGains()     # its defaults
    for text, msg in [
        ('type = "firas"\ngains = { k_rep = -1.0 }', "vehicles[0].controller.gains.k_rep: must be a finite number > 0"),
        ('type = "firas"\ngains = { k_rep = nan }', "vehicles[0].controller.gains.k_rep: must be a finite number > 0"),
        ('type = "firas"\ngains = { reach = 1.0 }', "vehicles[0].controller.gains.reach: unknown field"),
        ('type = "apf"\ngains = { k_rep = 1.0 }', "vehicles[0].controller.gains: only a registered method has gains"),
        ('type = "mpc"', "vehicles[0].controller.type: must be one of none, gyroscopic, apf, cbf, firas, got 'mpc'"),
    ]:
        with pytest.raises(ScenarioError) as err:
            _scene(text)
        assert str(err.value).startswith(msg), str(err.value)
        assert "\n" not in str(err.value)


def test_where_a_registered_method_cannot_run_it_is_refused_in_one_line():
    from gyroavoid.simulation import AvoidanceController, simulate, simulate_batch
    sc = _scene('type = "firas"', duration=1.0)
    with pytest.raises(ScenarioError, match=r"^controller.type: the registered method 'firas' runs in simulate\(\) only"):
        simulate_batch([sc])
    with pytest.raises(ScenarioError, match=r"^controller.type: the registered method 'firas' runs in simulate"):
        AvoidanceController(sc.vehicles[0], dt=0.01)
    with_sensor = dataclasses.replace(sc, vehicles=(dataclasses.replace(sc.vehicles[0], sensor=_sensor()),))
    with pytest.raises(ScenarioError, match=r"^vehicles\[0\].sensor: the registered method 'firas' sees the true"):
        simulate(with_sensor)
    two = dataclasses.replace(sc, vehicles=(sc.vehicles[0], dataclasses.replace(
        sc.vehicles[0], name="r", position=np.array([0.0, -1.5, 1.0]), goal=dataclasses.replace(
            sc.vehicles[0].goal, position=np.array([5.0, -1.5, 1.0])))))
    with pytest.raises(ScenarioError, match=r"^controller.type: the registered method 'firas' of vehicle 'q' flies alone"):
        simulate(two)


def _sensor():
    from gyroavoid.simulation.sensing import SensorConfig
    return SensorConfig()


def test_a_force_that_is_not_finite_stops_the_run_with_its_time():
    from gyroavoid.simulation import simulate

    def broken(gains, t, x, v, R, normals, distances):
        return np.array([np.nan if len(distances) else 0.0, 0.0, 0.0]), 0.0

    register_method(AvoidanceMethod("broken", force=broken))
    try:
        with pytest.raises(ValueError, match=r"controller.type 'broken': force returned f = \[nan, 0.0, 0.0\]"):
            simulate(_scene('type = "broken"', duration=6.0))
        with pytest.raises(ScenarioError, match=r"controller.gains: the 'broken' method has no gains"):
            _scene('type = "broken"\ngains = { k = 1.0 }')
    finally:
        unregister_method("broken")
    assert "broken" not in method_names()


def test_registering_is_checked():
    with pytest.raises(ValueError, match="exists already"):
        register_method(AvoidanceMethod("apf", force=firas))
    with pytest.raises(ValueError, match="needs a force function"):
        register_method(AvoidanceMethod("nothing"))
    with pytest.raises(ValueError, match="must be a frozen dataclass"):
        register_method(AvoidanceMethod("dicty", force=firas, gains=dict))

    @dataclass
    class Loose:
        k: float = 1.0

    with pytest.raises(ValueError, match="must be a frozen dataclass"):
        register_method(AvoidanceMethod("loose", force=firas, gains=Loose))
    with pytest.raises(ValueError, match="'k_g' is a controller field"):
        register_method(AvoidanceMethod("k_g", force=firas))
    unregister_method("apf")                # the built-in methods stay
    assert "apf" in method_names()


def test_a_campaign_compares_the_registered_method_with_the_builtin_ones(tmp_path):
    from gyroavoid.campaign import loads_campaign, read_rows, run_campaign
    spec = loads_campaign("""
name = "firas-vs-gyro"
model = "quadrotor"
methods = ["gyroscopic", "firas"]
seeds = 2
[[scenes]]
kind = "sphere-field"
count = 6
duration = 15.0
[controller.firas]
gains = { grid = [{ k_rep = 0.05 }, { k_rep = 0.1 }] }
""")
    assert len(spec.runs) == 6                    # 2 seeds x (gyroscopic + firas x 2 gains)
    db = tmp_path / "c.sqlite"
    summary = run_campaign(spec, db, workers=1, progress=False)
    assert summary.completed == 6
    rows = read_rows(db)
    assert {r["method"] for r in rows} == {"gyroscopic", "firas"}
    assert all(r["status"] in ("success", "stuck", "timeout", "collision") for r in rows), [r["error"] for r in rows]
    firas_rows = [r for r in rows if r["method"] == "firas"]
    assert len({r["params"] for r in firas_rows}) == 2 and len({r["hash"] for r in rows}) == 6
    # worker processes would not know it: refused before any row is written, not 6 error rows
    with pytest.raises(ValueError, match=r"^method 'firas' is registered in this process only"):
        run_campaign(spec, tmp_path / "w2.sqlite", workers=2, progress=False)
    assert not (tmp_path / "w2.sqlite").exists() or read_rows(tmp_path / "w2.sqlite") == []


def test_docs_extending_method_example_runs_and_flies_as_this_file_s():
    """docs/extending.md's method example, run as written (registered under another name), flies
    this file's firas exactly, and its scenario table loads."""
    import re
    from pathlib import Path

    from gyroavoid.simulation import simulate
    doc = (Path(__file__).resolve().parents[1] / "docs" / "extending.md").read_text(encoding="utf-8")
    block = next(b for b in re.findall(r"```python\n(.*?)```", doc, flags=re.S) if "register_method(" in b)
    assert 'register_method(AvoidanceMethod("firas", force=firas, gains=FirasGains))' in block
    ns: dict = {"__name__": "docs_extending_method"}
    exec(compile(block.replace('AvoidanceMethod("firas"', 'AvoidanceMethod("firas_doc"'), "docs/extending.md",
                 "exec", dont_inherit=True), ns)
    try:
        table = re.findall(r"```toml\n(\[vehicles.controller\].*?)```", doc, flags=re.S)[0]
        ctrl = "\n".join(line for line in table.splitlines()[1:]).replace('"firas"', '"firas_doc"')
        sc = _scene(ctrl)
        assert sc.vehicles[0].controller.gains == ns["FirasGains"](k_rep=0.08, d0=1.2)
        doc_run = simulate(_scene(ctrl))
        mine = simulate(_scene(ctrl.replace('"firas_doc"', '"firas"')))
        np.testing.assert_array_equal(doc_run.position, mine.position)
        assert doc_run.metrics["vehicles"][0]["min_clearance_m"] > 0.05
    finally:
        unregister_method("firas_doc")
