"""Flying on lidar points only: a vehicle with a ``lidar`` (scenario table ``[vehicles.lidar]``,
simulation/lidar.py LidarFeed) is simulated by ``simulate`` like any other, its controller fed
the groups of its scans instead of the true pairs; clearance and collisions stay the true ones."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate
from gyroavoid.simulation.lidar import Lidar

FIG4_LIDAR = Lidar(rays_h=180, rays_v=32, fov_v_deg=90.0, range=3.0)


def _with_lidar(sc, lidar):
    v = dataclasses.replace(sc.vehicles[0], lidar=lidar)
    return dataclasses.replace(sc, vehicles=(v,) + tuple(sc.vehicles[1:]))


@pytest.fixture(scope="module")
def fig4():
    sc = load_scenario("paper-quadrotor")
    return simulate(sc), simulate(_with_lidar(sc, FIG4_LIDAR))


def test_paper_quadrotor_on_lidar_points(fig4):
    perfect, lidar = fig4
    ref, m = perfect.metrics["vehicles"][0], lidar.metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.5 * ref["min_clearance_m"]
    assert m["final_position_error_m"] < 0.05
    assert m["time_to_goal_s"] is not None and abs(m["time_to_goal_s"] - ref["time_to_goal_s"]) < 1.5
    assert np.all(np.isfinite(lidar.controls)) and np.all(np.isfinite(lidar.position))
    # the lidar's own metrics: the pole is unknown only while it has entered the detection range
    # and no scan has seen it yet (at most one scan interval, 0.05 s: 25 periods of 2 ms), and
    # the nearest group lies within a point spacing (3.1 cm at 1 m for 2 deg) of the true clearance
    steps = round(lidar.metrics["duration_s"] / lidar.metrics["dt_s"])
    assert 0 < m["unseen_fraction"] * steps <= 25
    assert 0.0 < m["peak_range_error_m"] < 0.05


def test_the_lidar_changes_what_the_controller_knows_not_the_true_clearance(fig4):
    perfect, lidar = fig4
    # the trajectories differ (the controller saw groups), yet each run's clearance series is the
    # true distance to the pole: recompute it for the lidar run from its positions
    assert np.abs(perfect.position - lidar.position[: len(perfect.position)]).max() > 1e-4
    pole = lidar.scenario.obstacles[0]
    from gyroavoid.geometry.proximity import proximity
    from gyroavoid.geometry.shapes import Pose
    shape = lidar.scenario.vehicles[0].shape
    for k in range(0, len(lidar.t), 97):
        d = proximity(shape, Pose(lidar.position[k, 0], lidar.rotation[k, 0]), pole.shape,
                      Pose(pole.position, pole.attitude)).distance
        assert abs(d - lidar.clearance[k, 0]) < 1e-6


def test_a_noisy_lidar_run_is_repeatable():
    sc = load_scenario("headon-cylinder")
    lid = Lidar(rays_h=90, rays_v=16, fov_v_deg=90.0, range=3.0, noise_std=0.01, seed=4)
    a = simulate(_with_lidar(sc, lid))
    b = simulate(_with_lidar(sc, lid))
    assert np.array_equal(a.position, b.position) and np.array_equal(a.controls, b.controls)
    c = simulate(_with_lidar(sc, dataclasses.replace(lid, seed=5)))
    assert not np.array_equal(a.position, c.position)


def test_blending_scans_lowers_the_peak_command_rate_and_v2_rise():
    sc = load_scenario("headon-cylinder")
    out = {}
    for smooth in (False, True):
        r = simulate(_with_lidar(sc, dataclasses.replace(FIG4_LIDAR, smooth=smooth)))
        out[smooth] = r.metrics["vehicles"][0]
        assert not out[smooth]["collided"]
    assert out[True]["peak_command_rate"] < 0.7 * out[False]["peak_command_rate"]
    assert out[True]["max_lyapunov_increase"] < 0.1 * out[False]["max_lyapunov_increase"]


def test_a_popup_obstacle_is_scanned_only_once_it_exists():
    from gyroavoid.geometry.shapes import Sphere
    from gyroavoid.simulation.lidar import LidarFeed
    from gyroavoid.simulation.spec import ObstacleSpec
    from gyroavoid.simulation.world import pack_world
    sc = _with_lidar(load_scenario("headon-cylinder"), FIG4_LIDAR)
    sc = dataclasses.replace(sc, obstacles=(ObstacleSpec(Sphere(0.3), (1.0, 0.0, sc.vehicles[0].position[2]),
                                                         appears_at=0.5),))
    w = pack_world(sc)
    feed = LidarFeed(sc, w)
    from gyroavoid.simulation.sensing import MEM_VALID
    feed.before(0)
    assert w.sense_mem[:, MEM_VALID].sum() == 0      # nothing there at t = 0
    k = int(round(0.5 / sc.dt))
    feed.before(k - k % feed.tracks[0]["every"] + feed.tracks[0]["every"])
    assert w.sense_mem[:, MEM_VALID].sum() >= 1      # the next scan sees it


def test_scenario_file_lidar_table_runs_from_the_cli(tmp_path):
    from gyroavoid.cli import main
    f = tmp_path / "lid.toml"
    f.write_text("""
name = "lidar-pole"
duration = 14.0
dt = 0.01
[environment]
gravity = [0.0, 0.0, -9.81]
[[vehicles]]
name = "q"
model = "quadrotor"
position = [0.0, 0.0, 1.0]
goal = { position = [6.0, 0.0, 1.0] }
lidar = { rays_h = 120, rays_v = 24, fov_v_deg = 90.0, range = 3.0, rate_hz = 25.0, noise_std = 0.005, seed = 3 }
[[obstacles]]
type = "cylinder"
radius = 0.3
length = 4.0
position = [3.0, 0.1, 1.0]
""")
    out = tmp_path / "run"
    assert main(["run", str(f), "--out", str(out), "--no-figure", "--no-replay"]) == 0
    m = json.loads((out / "metrics.json").read_text())["vehicles"][0]
    assert m["collided"] is False and m["min_clearance_m"] > 0.1 and m["final_position_error_m"] < 0.1
    assert "unseen_fraction" in m and "peak_range_error_m" in m


@pytest.mark.parametrize("table, field, problem", [
    ('lidar = { rays_h = 0 }', "vehicles[0].lidar.rays_h", "integer >= 1"),
    ('lidar = { range = -1.0 }', "vehicles[0].lidar.range", "> 0"),
    ('lidar = { rate_hz = nan }', "vehicles[0].lidar.rate_hz", "finite"),
    ('lidar = { groups = 1000 }', "vehicles[0].lidar.groups", "at most"),
    ('lidar = { beams = 3 }', "vehicles[0].lidar.beams", "unknown"),
    ('lidar = { smooth = 1 }', "vehicles[0].lidar.smooth", "true or false"),
    ('lidar = { axis = [0.0, 0.0, 1.0] }', "vehicles[0].lidar.axis", "vertical"),
    ('lidar = {}\nsensor = { range = 2.0 }', "vehicles[0].lidar", "not both"),
    ('lidar = { projection = "fisheye" }', "vehicles[0].lidar.projection", "must be one of"),
    ('lidar = { projection = "pinhole" }', "vehicles[0].lidar.fov_h_deg", "below 180"),
    ('lidar = { projection = "pinhole", fov_h_deg = 90.0, fov_v_deg = 180.0 }', "vehicles[0].lidar.fov_v_deg",
     "below 180"),
    ('lidar = { projection = 3 }', "vehicles[0].lidar.projection", "string"),
    ('lidar = { noise_model = "cubic" }', "vehicles[0].lidar.noise_model", "must be one of"),
    ('lidar = { dropout = 1.0 }', "vehicles[0].lidar.dropout", "[0, 1)"),
    ('lidar = { dropout = -0.1 }', "vehicles[0].lidar.dropout", "[0, 1)"),
    ('lidar = { dropout = nan }', "vehicles[0].lidar.dropout", "finite"),
    ('lidar = { dropout = "some" }', "vehicles[0].lidar.dropout", "number"),
    ('lidar = { min_range = 6.0 }', "vehicles[0].lidar.min_range", "[0, 5)"),
    ('lidar = { min_range = -0.2 }', "vehicles[0].lidar.min_range", ">= 0"),
    ('lidar = { down_rays = -1 }', "vehicles[0].lidar.down_rays", "integer >= 0"),
    ('lidar = { down_rays = 2.5 }', "vehicles[0].lidar.down_rays", "integer"),
    ('lidar = { down_rays = 4, down_fov_deg = 180.0 }', "vehicles[0].lidar.down_fov_deg", "(0, 180)"),
])
def test_bad_lidar_tables_are_one_line_errors_naming_the_field(tmp_path, capsys, table, field, problem):
    from gyroavoid.cli import main
    f = tmp_path / "bad.toml"
    f.write_text(f"""
name = "bad"
[[vehicles]]
model = "quadrotor"
goal = {{ position = [1.0, 0.0, 1.0] }}
{table}
""")
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err and problem in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_the_batch_refuses_a_lidar_vehicle():
    from gyroavoid.simulation.batch import simulate_batch
    sc = _with_lidar(load_scenario("headon-cylinder"), FIG4_LIDAR)
    with pytest.raises(ValueError, match=r"scenarios\[0\]: a lidar vehicle is flown by simulate\(\)"):
        simulate_batch([sc])


def test_a_campaign_lidar_table_flies_the_same_scenes_on_points(tmp_path):
    from gyroavoid.campaign.spec import loads_campaign
    spec = loads_campaign("""
name = "lidar-mini"
model = "quadrotor"
methods = ["gyroscopic"]
seeds = 1
[lidar]
enabled = { grid = [false, true] }
rays_h = 90
rays_v = 16
fov_v_deg = 90.0
range = 3.0
[[scenes]]
kind = "sphere-field"
count = 4
""")
    assert len(spec.runs) == 2
    lid = [r for r in spec.runs if r.vehicle["lidar"] is not None]
    off = [r for r in spec.runs if r.vehicle["lidar"] is None]
    assert len(lid) == len(off) == 1 and lid[0].axes["lidar.enabled"] is True
    from gyroavoid.campaign.runner import run_scenario
    sc_l = run_scenario(lid[0])[1]
    sc_o = run_scenario(off[0])[1]
    v = sc_l.vehicles[0]
    assert v.lidar is not None and v.lidar.rays_h == 90 and v.lidar.seed == lid[0].seed   # seed: the scene's
    assert sc_o.vehicles[0].lidar is None
    assert [o.position.tolist() for o in sc_l.obstacles] == [o.position.tolist() for o in sc_o.obstacles]


def test_memory_keeps_what_left_a_narrow_field_of_view():
    # a 90 deg x 90 deg lidar looking ahead: Fig. 4's pole leaves the view while the vehicle goes
    # round it (within the 1 m detection range for about 5 s); without memory the controller
    # forgets it for 13 % of the run (measured 0.129), with 10 s of memory it keeps it
    sc = load_scenario("paper-quadrotor")
    out = {}
    for mem in (0.0, 10.0):
        lid = Lidar(rays_h=45, rays_v=16, fov_h_deg=90.0, fov_v_deg=90.0, range=3.0, memory_s=mem)
        out[mem] = simulate(_with_lidar(sc, lid)).metrics["vehicles"][0]
        assert not out[mem]["collided"]
    assert out[0.0]["unseen_fraction"] > 0.1
    assert out[10.0]["unseen_fraction"] < 0.005
    assert out[10.0]["min_clearance_m"] > out[0.0]["min_clearance_m"]


def test_field_of_view_test_of_directions():
    lid = Lidar(fov_h_deg=90.0, fov_v_deg=60.0)
    c, s = np.cos(0.7), np.sin(0.7)
    assert lid.sees([[1, 0, 0], [0, 1, 0], [-1, 0, 0], [c, s, 0], [c, 0, s], [np.cos(0.8), np.sin(0.8), 0]]).tolist() \
        == [True, False, False, True, False, False]
    side = Lidar(fov_h_deg=90.0, axis=(0.0, 1.0, 0.0))
    assert side.sees([[1, 0, 0], [0, 1, 0]]).tolist() == [False, True]
    assert Lidar().sees([[-1, 0, 0]]).tolist() == [True]      # 360 deg
    with pytest.raises(ValueError, match="memory_s"):
        Lidar(memory_s=-1.0)


# --------------------------------------------------------------------------- depth camera (pinhole)

def test_pinhole_pixels_lie_evenly_on_the_image_plane_out_to_the_fields_of_view():
    cam = Lidar(projection="pinhole", rays_h=9, rays_v=5, fov_h_deg=90.0, fov_v_deg=60.0, range=4.0)
    d = cam.directions().reshape(9, 5, 3)          # (column, row): pattern frame = body (axis x)
    assert np.allclose(np.linalg.norm(d, axis=2), 1.0)
    y, z = d[..., 1] / d[..., 0], d[..., 2] / d[..., 0]   # image-plane coordinates
    assert np.allclose(np.diff(y, axis=0), np.tan(np.radians(45.0)) * 2 / 8)   # even in the plane ...
    assert np.allclose(np.diff(z, axis=1), np.tan(np.radians(30.0)) * 2 / 4)
    ang = np.degrees(np.arctan(y[:, 2]))
    assert np.isclose(ang[0], -45.0) and np.isclose(ang[-1], 45.0)             # ... out to the edges
    assert not np.allclose(np.diff(ang), np.diff(ang)[0])                      # and not even in angle
    # the central pixels' spacing, the coarser of the two (vertical: 2 tan 30° / 4 on the plane)
    assert np.isclose(cam.resolution_rad, np.arctan(2 * np.tan(np.radians(30.0)) / 4))
    # a pinhole looking sideways: its optical axis is the pattern's
    side = Lidar(projection="pinhole", rays_h=3, rays_v=3, fov_h_deg=60.0, fov_v_deg=60.0, axis=(0.0, 1.0, 0.0))
    assert np.allclose(side.directions()[4], [0.0, 1.0, 0.0])


def test_pinhole_range_is_a_depth_along_the_optical_axis():
    from gyroavoid.geometry.shapes import Box
    wall = [(Box((0.2, 20.0, 20.0)), np.array([2.1, 0.0, 0.0]), np.eye(3))]   # its face at depth 2.0 m
    kw = dict(projection="pinhole", rays_h=32, rays_v=24, fov_h_deg=80.0, fov_v_deg=60.0)
    pts = Lidar(range=2.05, **kw).scan(np.zeros(3), np.eye(3), wall)
    assert len(pts) == 32 * 24                     # every pixel, the corners included ...
    assert np.allclose(pts[:, 0], 2.0)             # ... at depth 2 m
    assert np.linalg.norm(pts, axis=1).max() > 2.05 * 1.2   # corner rays reach past `range` along the ray
    assert len(Lidar(range=1.95, **kw).scan(np.zeros(3), np.eye(3), wall)) == 0
    # a spherical lidar's range is along each ray: its oblique rays miss the same wall
    lid = Lidar(rays_h=32, rays_v=24, fov_h_deg=80.0, fov_v_deg=60.0, range=2.05).scan(np.zeros(3), np.eye(3), wall)
    assert 0 < len(lid) < 32 * 24 // 4


def test_pinhole_sees_its_frustum_only():
    cam = Lidar(projection="pinhole", fov_h_deg=90.0, fov_v_deg=60.0)
    t30 = np.tan(np.radians(30.0))
    dirs = np.array([[1, 0, 0], [1, 0.99, 0], [1, 1.01, 0], [1, 0.99, 0.99 * t30], [1, 0.5, 1.01 * t30],
                     [-1, 0, 0], [0, 1, 0]], float)
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    assert cam.sees(dirs).tolist() == [True, True, False, True, False, False, False]
    assert cam.sees(cam.directions()).all()


def test_a_quadrotor_flies_round_the_pole_on_a_forward_depth_camera():
    """Fig. 4 on a forward depth camera only (90 deg x 60 deg, 64 x 48 pixels, 3 m depth):
    no collision, at the goal within 0.5 s of the perfect-knowledge run (measured 22.99 s against
    22.89 s, 0.356 m clear). The pole leaves the 90-degree view while the vehicle goes round it
    (unknown within the detection range for 13 % of the run, measured 0.131); 10 s of memory
    keeps it known (measured 0.0005) and the vehicle clearer (0.509 m), but the remembered group,
    a plane carried by the motion, stays beside the path after the pole is passed and slows the
    last centimetres: 4.1 cm from the goal at 30 s (docs/meshes.md)."""
    sc = load_scenario("paper-quadrotor")
    perfect = simulate(sc).metrics["vehicles"][0]
    kw = dict(projection="pinhole", rays_h=64, rays_v=48, fov_h_deg=90.0, fov_v_deg=60.0, range=3.0)
    m = simulate(_with_lidar(sc, Lidar(**kw))).metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.25
    assert m["time_to_goal_s"] is not None and abs(m["time_to_goal_s"] - perfect["time_to_goal_s"]) < 0.5
    # the pole half out of view: the nearest point the camera sees is not the pole's nearest
    # (measured peak range error 0.48 m), so no bound on it is asserted here
    assert 0.05 < m["unseen_fraction"] < 0.2
    kept = simulate(_with_lidar(sc, Lidar(memory_s=10.0, **kw))).metrics["vehicles"][0]
    assert not kept["collided"] and kept["min_clearance_m"] > m["min_clearance_m"]
    assert kept["unseen_fraction"] < 0.005
    assert kept["final_position_error_m"] < 0.06


# --------------------------------------------------------------------------- depth noise and dropouts

def _wall_at(depth):
    from gyroavoid.geometry.shapes import Box
    return [(Box((0.2, 40.0, 40.0)), np.array([depth + 0.1, 0.0, 0.0]), np.eye(3))]   # its face at `depth` m


def test_quadratic_noise_grows_with_the_square_of_the_depth():
    """noise_model = "quadratic": each ray's range error has standard deviation noise_std · z²
    (z the true depth): normalised by it, the errors of 3,072 pixels on a wall square to the
    normal (mean 0, deviation 1 within 5 %) at 1.5 m and at 3 m, and the raw spread grows 4x."""
    kw = dict(projection="pinhole", rays_h=64, rays_v=48, fov_h_deg=80.0, fov_v_deg=60.0, range=4.0,
              noise_std=0.004, noise_model="quadratic")

    def errors(cam, z):   # along each ray, m
        pts = cam.scan(np.zeros(3), np.eye(3), _wall_at(z))
        assert len(pts) == 64 * 48
        return np.linalg.norm(pts, axis=1) - z / cam.directions()[:, 0]   # body = pattern frame

    spread = []
    for z in (1.5, 3.0):
        err = errors(Lidar(seed=7, **kw), z)
        u = err / (0.004 * z * z)
        assert abs(u.mean()) < 0.08 and abs(u.std() - 1.0) < 0.05
        spread.append(err.std())
    assert 3.6 < spread[1] / spread[0] < 4.4
    # the constant model at the same noise_std: 4 mm at either depth
    for z in (1.5, 3.0):
        assert abs(errors(Lidar(seed=7, **{**kw, "noise_model": "constant"}), z).std() / 0.004 - 1.0) < 0.05


def test_dropouts_remove_that_fraction_of_returns_and_nothing_else():
    """dropout = 0.3: about 30 % of the rays return nothing (binomial, 3,072 rays: within four
    standard deviations); the points kept are a subset of the same seed's scan without dropouts
    (the noise is drawn first, from the same stream), so a pattern without dropouts scans as before."""
    kw = dict(projection="pinhole", rays_h=64, rays_v=48, fov_h_deg=80.0, fov_v_deg=60.0, range=4.0,
              noise_std=0.01, seed=3)
    full = Lidar(**kw).scan(np.zeros(3), np.eye(3), _wall_at(2.0))
    holed = Lidar(dropout=0.3, **kw).scan(np.zeros(3), np.eye(3), _wall_at(2.0))
    n = 64 * 48
    assert len(full) == n
    assert abs(len(holed) / n - 0.7) < 4.0 * np.sqrt(0.21 / n)
    assert {tuple(p) for p in holed} <= {tuple(p) for p in full}
    # successive scans drop different rays
    cam = Lidar(dropout=0.3, **kw)
    a, b = (cam.scan(np.zeros(3), np.eye(3), _wall_at(2.0)) for _ in range(2))
    assert {tuple(np.round(p, 3)) for p in a} != {tuple(np.round(p, 3)) for p in b}


def test_fig4_on_a_noisy_depth_camera_with_holes():
    """Fig. 4 on the forward depth camera of the test above with a stereo camera's errors:
    σ = 1 cm · z² (4 cm at 2 m) and 20 % of the pixels missing at every scan. No collision and at
    the goal (measured: 0.462 m clear, at the goal in 22.64 s against 22.99 s noise-free, 2.5 mm
from it at the end; docs/meshes.md)."""
    sc = load_scenario("paper-quadrotor")
    kw = dict(projection="pinhole", rays_h=64, rays_v=48, fov_h_deg=90.0, fov_v_deg=60.0, range=3.0)
    clean = simulate(_with_lidar(sc, Lidar(**kw))).metrics["vehicles"][0]
    m = simulate(_with_lidar(sc, Lidar(noise_std=0.01, noise_model="quadratic", dropout=0.2, seed=5, **kw))
                 ).metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.25
    assert m["time_to_goal_s"] is not None and abs(m["time_to_goal_s"] - clean["time_to_goal_s"]) < 0.5
    assert m["final_position_error_m"] < 0.05


def test_min_range_loses_the_returns_nearer_than_it():
    """min_range: a depth camera's minimum depth (a pinhole's is a depth, as its range): a wall at
    0.25 m is invisible to a camera whose minimum is 0.3 m, whole at 0.35 m; a spherical lidar's
    minimum is along each ray, so its oblique rays still see the wall at 0.25 m."""
    kw = dict(rays_h=16, rays_v=12, fov_h_deg=80.0, fov_v_deg=60.0, range=4.0, min_range=0.3)
    cam = Lidar(projection="pinhole", **kw)
    assert len(cam.scan(np.zeros(3), np.eye(3), _wall_at(0.25))) == 0
    assert len(cam.scan(np.zeros(3), np.eye(3), _wall_at(0.35))) == 16 * 12
    lid = Lidar(**kw).scan(np.zeros(3), np.eye(3), _wall_at(0.25))
    assert 0 < len(lid) < 16 * 12 and np.linalg.norm(lid, axis=1).min() >= 0.3


# --------------------------------------------------------------------------- downward sensor (blind cone)

def test_the_downward_sensor_is_a_grid_about_body_minus_z_that_sees_beneath():
    """down_rays = 3 over 90 deg: 9 more rays, the centre one straight down, the corners at 45 deg
    per axis; a small box 0.5 m beneath the vehicle, inside the blind cone of a lidar with a
    90-degree vertical field, is seen only with it (its top at 0.5 m)."""
    from gyroavoid.geometry.shapes import Box
    lid = Lidar(rays_h=90, rays_v=16, fov_v_deg=90.0, range=3.0)
    both = Lidar(rays_h=90, rays_v=16, fov_v_deg=90.0, range=3.0, down_rays=3, down_fov_deg=90.0)
    d = both.directions()
    assert d.shape == (90 * 16 + 9, 3) and np.allclose(d[: 90 * 16], lid.directions())
    down = d[90 * 16:]
    assert np.allclose(np.linalg.norm(down, axis=1), 1.0) and np.allclose(down[4], [0.0, 0.0, -1.0])
    assert np.allclose(np.abs(down[0, :2] / down[0, 2]), 1.0)          # a corner: tan 45 deg on both axes
    assert both.sees(np.array([[0.0, 0.0, -1.0]])).all() and not lid.sees(np.array([[0.0, 0.0, -1.0]])).any()
    box = [(Box((0.3, 0.3, 0.2)), np.array([0.0, 0.0, -0.6]), np.eye(3))]   # its top at z = -0.5
    assert len(lid.scan(np.zeros(3), np.eye(3), box)) == 0
    pts = both.scan(np.zeros(3), np.eye(3), box)
    assert len(pts) >= 1 and np.allclose(pts[:, 2], -0.5)
    # with a pinhole camera: the downward rays' range is along each ray, the camera's a depth
    cam = Lidar(projection="pinhole", rays_h=8, rays_v=6, fov_h_deg=80.0, fov_v_deg=60.0, range=3.0,
                down_rays=3, down_fov_deg=90.0)
    pts = cam.scan(np.zeros(3), np.eye(3), box)
    assert len(cam.directions()) == 8 * 6 + 9 and len(pts) >= 1 and np.allclose(pts[:, 2], -0.5)


def test_a_downward_sensor_removes_the_lidar_campaigns_one_collision():
    """The lidar-quadrotor campaign's one collision (mixed scene, seed 12: an obstacle beneath the
    vehicle inside the blind cone of its 90-degree vertical field, measured -5.6 mm) does not
    happen with an 8 x 8 downward sensor over 45 deg (measured 0.404 m clear, at the goal in
    14.84 s against 14.05 s for the colliding run)."""
    from gyroavoid.campaign.runner import run_scenario
    from gyroavoid.campaign.spec import load_campaign
    run = next(r for r in load_campaign("lidar-quadrotor").runs
               if r.kind == "mixed" and r.seed == 12 and r.vehicle.get("lidar"))
    _, sc = run_scenario(run)
    lid = sc.vehicles[0].lidar
    blind = simulate(_with_lidar(sc, lid)).metrics["vehicles"][0]
    assert blind["collided"]
    m = simulate(_with_lidar(sc, dataclasses.replace(lid, down_rays=8, down_fov_deg=45.0))).metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > 0.3 and m["time_to_goal_s"] is not None


def test_the_downward_sensor_campaign_file_is_lidar_quadrotor_with_the_sensor():
    """examples/campaigns/lidar-down-quadrotor.toml (its report is quoted in docs/meshes.md): the
    lidar runs of the built-in lidar-quadrotor, scene for scene, with an 8 x 8 downward sensor."""
    from pathlib import Path

    from gyroavoid.campaign.spec import load_campaign
    down = load_campaign(Path(__file__).resolve().parents[1] / "examples" / "campaigns" / "lidar-down-quadrotor.toml")
    base = [r for r in load_campaign("lidar-quadrotor").runs if r.vehicle.get("lidar")]
    assert len(down.runs) == len(base) == 180
    key = lambda r: (r.kind, r.seed, json.dumps(dict(r.scene_params), sort_keys=True))   # noqa: E731
    assert sorted(map(key, down.runs)) == sorted(map(key, base))
    for r in down.runs:
        assert r.vehicle["lidar"] == {**{k: v for k, v in base[0].vehicle["lidar"].items() if k != "enabled"},
                                      "down_rays": 8, "down_fov_deg": 45.0}


# --------------------------------------------------------------------------- fleets with lidars

FLEET_LIDAR = """
name = "fleet-lidar"
duration = 40.0
dt = 0.004
record_every = 5
[environment]
gravity = [0.0, 0.0, -9.81]
[fleet]
count = 4
model = "quadrotor"
name = "q"
start = { kind = "grid", center = [0.0, 0.0, 1.5], spacing = 4.0, dims = [2, 2, 1], attitude = "identity" }
formation = "antipodal"
tolerance = 0.05
LIDAR
[[obstacles]]
type = "sphere"
radius = 0.5
position = [0.0, 0.0, 1.5]
"""


def test_a_fleet_flies_on_its_lidars():
    """[fleet] lidar = {...}: every vehicle of the fleet scans for itself (its own noise stream)
    and knows the other vehicles by their positions, as a fleet does without lidars. Four
    quadrotors swap corners diagonally through a ball at the centre: no collision, all at their
    goals (measured 11.9-14.5 s and 0.227 m clear on the lidars; 12.7 s each and 0.364 m with
    perfect knowledge, where the four paths stay symmetric)."""
    from gyroavoid.scenarios import loads_scenario
    table = 'lidar = { rays_h = 180, rays_v = 32, fov_v_deg = 90.0, range = 3.0, noise_std = 0.01, down_rays = 8 }'
    sc = loads_scenario(FLEET_LIDAR.replace("LIDAR", table))
    assert all(v.lidar is not None and v.lidar.down_rays == 8 for v in sc.vehicles) and len(sc.vehicles) == 4
    res = simulate(sc)
    f = res.metrics["fleet"]
    assert f["collided_count"] == 0 and f["reached_count"] == 4 and f["min_clearance_m"] > 0.15
    times = [v["time_to_goal_s"] for v in res.metrics["vehicles"]]
    assert all("unseen_fraction" in v for v in res.metrics["vehicles"])
    assert max(times) - min(times) > 0.1      # each vehicle's scans (and noise) are its own
    perfect = simulate(loads_scenario(FLEET_LIDAR.replace("LIDAR", ""))).metrics
    assert perfect["fleet"]["collided_count"] == 0 and perfect["fleet"]["reached_count"] == 4


def test_a_fleet_takes_a_sensor_or_a_lidar_not_both(tmp_path, capsys):
    from gyroavoid.cli import main
    f = tmp_path / "bad.toml"
    f.write_text(FLEET_LIDAR.replace("LIDAR", 'lidar = { range = 3.0 }\nsensor = { range = 2.0 }'))
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "fleet.lidar" in err and "not both" in err
    f.write_text(FLEET_LIDAR.replace("LIDAR", 'lidar = { dropout = 2.0 }'))
    assert main(["run", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "fleet.lidar.dropout" in capsys.readouterr().err
