"""A vehicle model added from outside the package (issue 12): the toy "tug" below — a fully
actuated rigid body whose six actuators give the body wrench directly (B = I₆) — is defined
and registered in this file only (no package file edited), then read from a scenario file,
flown past a sphere, generated at its own scene scale, and named in a campaign spec.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
import pytest

from gyroavoid.control.config import ControllerConfig
from gyroavoid.geometry import Box
from gyroavoid.vehicles import MODELS, SceneScale, register_model, unregister_model


# --- the whole extension: one class and one registry line -------------------------------------

@dataclass(frozen=True)
class Tug:
    """A cube of side ``size`` m and mass ``mass`` kg whose actuators give torque and force
    along the body axes directly (u = [τ; f], N m and N): a ThrusterModel (vehicles/model.py)."""

    mass: float = 20.0                                   # kg
    inertia: tuple[float, float, float] = (1.2, 1.2, 1.2)  # kg m²
    size: float = 0.6                                    # m

    model_name: ClassVar[str] = "tug"
    fully_actuated: ClassVar[Literal[True]] = True
    scene_scale: ClassVar[SceneScale] = SceneScale(
        gravity=(0.0, 0.0, 0.0), orbit_rate=0.0, dt=0.02, duration=120.0, length=12.0, width=6.0, height=6.0,
        z_center=0.0, tolerance=0.1, attitude_goal=False, radius=(0.5, 1.0), ref_speed=0.5)

    def validated(self) -> Tug:
        for name in ("mass", "size"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"params.{name}: must be a finite number > 0, got {v!r}")
        return self

    def allocation_matrix(self) -> np.ndarray:
        return np.eye(6)

    def thrust_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        return None

    def allocation_weight_vector(self) -> np.ndarray:
        return np.ones(6)

    def default_shape(self) -> Box:
        return Box((self.size, self.size, self.size))

    def default_controller(self, profile: str = "safe") -> ControllerConfig:
        m = self.mass
        return ControllerConfig(type="gyroscopic", k_x=0.25 * m, k_v=m, K_R=(2.0,) * 3, K_omega=(2.0,) * 3,
                                k_g=2.0 * m, v_max=0.5, detection_range=2.5, activation="smooth",
                                gyro_force_limit=0.5 * m, profile=profile).validated()


# ------------------------------------------------------------------------------------------------

@pytest.fixture
def tug_registered():
    register_model(Tug)
    yield
    unregister_model("tug")


SCENE = """
name = "tug-past-a-sphere"
duration = 80.0
dt = 0.02

[[vehicles]]
name = "tug"
model = "tug"
position = [-5.0, 0.0, 0.0]
goal = { position = [5.0, 0.0, 0.0], tolerance = 0.1 }
params = { mass = 30.0 }

[[obstacles]]
type = "sphere"
radius = 1.0
position = [0.0, 0.05, 0.0]
"""


def test_a_model_registered_from_outside_is_loaded_and_flies_past_a_sphere(tug_registered):
    from gyroavoid.scenarios.loader import loads_scenario
    from gyroavoid.simulation import simulate

    sc = loads_scenario(SCENE)
    v = sc.vehicles[0]
    assert isinstance(v.params, Tug) and v.params.mass == 30.0 and v.shape == Box((0.6, 0.6, 0.6))
    r = simulate(sc)
    m = r.metrics["vehicles"][0]
    assert m["model"] == "tug"
    assert not m["collided"] and m["min_clearance_m"] > 0.2
    assert m["final_position_error_m"] < 0.1
    # no work by the term: with B = I₆ the force is the commanded one, and the speed stays bounded
    assert float(np.linalg.norm(np.asarray(r.velocity)[:, 0], axis=1).max()) < 1.1 * v.controller.v_max


def test_the_generators_and_campaigns_know_the_registered_model(tug_registered):
    from gyroavoid.campaign.spec import loads_campaign
    from gyroavoid.scenarios.generators import MODEL_SETTINGS, generate

    assert MODEL_SETTINGS["tug"].dt == 0.02 and "tug" in list(MODEL_SETTINGS)
    g = generate("sphere-field", 3, model="tug", count=4)
    sc = g.scenario
    assert sc.dt == 0.02 and sc.duration == 120.0 and isinstance(sc.vehicles[0].params, Tug)
    assert np.linalg.norm(g.goal - g.start) == pytest.approx(12.0, abs=1.0)
    spec = loads_campaign('name = "t"\nmodel = "tug"\nmethods = ["gyroscopic"]\nseeds = 2\n'
                          '[[scenes]]\nkind = "sphere-field"\n')
    assert spec.model == "tug"


def test_a_campaign_of_a_registered_model_runs_in_this_process_and_refuses_workers(tug_registered, tmp_path):
    """Worker processes import gyroavoid afresh and would store every run as an error: refused with
    a one-line reason; in this process the campaign runs."""
    from gyroavoid.campaign import read_rows, run_campaign
    from gyroavoid.campaign.spec import loads_campaign

    spec = loads_campaign('name = "t"\nmodel = "tug"\nmethods = ["gyroscopic"]\nseeds = 1\n'
                          '[[scenes]]\nkind = "sphere-field"\ncount = 3\n')
    with pytest.raises(ValueError, match="registered in this process only"):
        run_campaign(spec, tmp_path / "w.sqlite", workers=2, progress=False)
    run_campaign(spec, tmp_path / "c.sqlite", workers=1, progress=False)
    (row,) = read_rows(tmp_path / "c.sqlite")
    assert row["model"] == "tug" and row["status"] == "success" and not row["collided"]


def test_registration_checks_what_the_model_declares():
    @dataclass(frozen=True)
    class NoScale:
        mass: float = 1.0
        model_name: ClassVar[str] = "noscale"
        fully_actuated: ClassVar[bool] = True

    with pytest.raises(ValueError, match="scene_scale"):
        register_model(NoScale)

    with pytest.raises(ValueError, match="taken"):
        @dataclass(frozen=True)
        class Other(Tug):
            model_name: ClassVar[str] = "satellite"
        register_model(Other)
    with pytest.raises(ValueError, match="built-in"):
        unregister_model("quadrotor")
    assert "noscale" not in MODELS and "satellite" in MODELS


def test_unregistered_the_model_is_unknown_again():
    from gyroavoid.scenarios.loader import loads_scenario

    assert "tug" not in MODELS
    with pytest.raises(ValueError, match="unknown model 'tug'"):
        loads_scenario(SCENE)
