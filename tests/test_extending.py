"""A shape type added from outside the package (issue 12): the toy cone below is defined and
registered in this file only (no package file edited), then read from a scenario file, drawn,
saved and read back, and flown around: the vehicle keeps a positive clearance and reaches its
goal. The same code is docs/extending.md's example.

The cone has no distance in the compiled loop (``kind = SHAPE_COAL``): coal measures the
vehicle–cone pair from ``to_coal()`` between compiled periods, as it does for any pair the
kernel cannot measure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from gyroavoid.geometry import SHAPE_COAL, Shape, register_shape, shape_from_dict, unregister_shape
from gyroavoid.geometry.surface import revolution_mesh, wire_step


# --- the whole extension: one class and one registry line -------------------------------------

@dataclass(frozen=True)
class Cone(Shape):
    """A solid right circular cone along local z, apex up: base radius ``radius`` (m) at
    z = -length/2, apex at z = +length/2 (coal's convention: centred at mid-height)."""

    radius: float
    length: float
    type_name: ClassVar[str] = "cone"
    table_fields: ClassVar[dict[str, str]] = {"radius": "number", "length": "number"}
    kind: ClassVar[int] = SHAPE_COAL          # no closed form in the compiled loop: coal measures it

    def __post_init__(self):
        for name in ("radius", "length"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")

    def to_coal(self):
        import coal
        return coal.Cone(self.radius, self.length)

    @property
    def bounding_radius(self) -> float:
        return math.hypot(self.radius, 0.5 * self.length)

    def contains(self, points):
        q = np.asarray(points, float)
        h = 0.5 * self.length
        r_at_z = self.radius * (h - q[:, 2]) / self.length          # the radius at each height
        return (np.abs(q[:, 2]) <= h) & (np.hypot(q[:, 0], q[:, 1]) <= r_at_z)

    def surface_mesh(self, resolution):
        h = 0.5 * self.length            # one ring: the base rim; the apex and the base centre close it
        return revolution_mesh(np.array([self.radius]), np.array([-h]), h, -h, resolution,
                               sharp_rings=(0,), wire_every=wire_step(resolution))


SCENARIO = """
name = "cone-pass"
duration = 20.0
dt = 0.002
[environment]
gravity = [0.0, 0.0, -9.81]
[[vehicles]]
name = "quad"
model = "quadrotor"
position = [-3.0, 0.1, 1.0]
goal = { position = [3.0, 0.0, 1.0], tolerance = 0.05 }
[[obstacles]]
type = "cone"
radius = 0.6
length = 2.0
position = [0.0, 0.0, 1.0]
"""


@pytest.fixture
def cone_registered():
    register_shape(Cone)
    yield
    unregister_shape("cone")


def test_a_shape_registered_from_outside_is_loaded_drawn_saved_and_avoided(cone_registered, tmp_path):
    from gyroavoid.scenarios import loads_scenario
    from gyroavoid.simulation import simulate
    from gyroavoid.simulation.scene_io import load_run

    sc = loads_scenario(SCENARIO)
    cone = sc.obstacles[0].shape
    assert isinstance(cone, Cone) and cone == Cone(0.6, 2.0)

    # the TOML/JSON round trip, and the mesh it is drawn with (vertices on its surface)
    assert shape_from_dict(cone.to_dict()) == cone
    from gyroavoid.visualization.meshes import shape_mesh
    m = shape_mesh(cone)
    assert len(m.triangles) > 0 and np.all(np.isfinite(m.vertices))
    assert cone.contains(0.999 * m.vertices).all() and not cone.contains(1.001 * m.vertices).any()

    res = simulate(sc)
    v = res.metrics["vehicles"][0]
    print("cone-pass:", {k: v[k] for k in ("collided", "min_clearance_m", "time_to_goal_s")},
          "proximity:", res.metrics["proximity"])
    assert res.metrics["proximity"] != "compiled"        # the cone went through coal
    assert not v["collided"] and v["min_clearance_m"] > 0.0
    assert v["time_to_goal_s"] is not None and v["final_position_error_m"] < 0.05
    assert v["min_clearance_m"] < 1.0                     # it passed close enough to have had to avoid it

    res.save(tmp_path / "run")                            # scene.json holds the cone; it is read back
    saved = load_run(tmp_path / "run")
    assert saved.scenario.obstacles[0].shape == cone


def test_a_bad_value_of_the_new_shape_names_its_field(cone_registered):
    from gyroavoid.errors import ScenarioError
    from gyroavoid.scenarios import loads_scenario

    with pytest.raises(ScenarioError, match=r"^obstacles\[0\]\.radius: must be a finite number > 0, got -1\.0$"):
        loads_scenario(SCENARIO.replace("radius = 0.6", "radius = -1.0"))
    with pytest.raises(ScenarioError, match=r"^obstacles\[0\]\.length: missing \(a cone needs radius and length\)"):
        loads_scenario(SCENARIO.replace("length = 2.0\n", ""))
    with pytest.raises(ScenarioError, match=r"^obstacles\[0\]\.height: unknown key"):
        loads_scenario(SCENARIO.replace("length = 2.0", "length = 2.0\nheight = 1.0"))


def test_unregistered_the_type_is_unknown_again():
    from gyroavoid.errors import ScenarioError
    from gyroavoid.scenarios import loads_scenario

    with pytest.raises(ScenarioError, match=r"obstacles\[0\]\.type: unknown shape type 'cone'"):
        loads_scenario(SCENARIO)


def test_docs_extending_shows_this_very_class():
    """docs/extending.md's example is this file's Cone, character for character."""
    import inspect
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "extending.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", doc, flags=re.S)
    assert blocks and inspect.getsource(Cone) in blocks[0]
    assert "register_shape(Cone)" in blocks[0]
    ns: dict = {"__name__": "docs_extending"}   # run as written (no future import inherited from this file)
    exec(compile(blocks[0].replace("register_shape(Cone)\n", ""), "docs/extending.md", "exec", dont_inherit=True), ns)
    assert ns["Cone"](0.6, 2.0).to_dict() == {"type": "cone", "radius": 0.6, "length": 2.0}
