"""What the run figure draws (issue 17): vehicles with their attitude, multirotors as arms and
rotors, occluded paths below obstacles, min/max kept when decimating, legends off the data,
every panel explained."""
from __future__ import annotations

import json

import numpy as np
import pytest
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from gyroavoid.geometry import Sphere, quat_to_matrix
from gyroavoid.simulation import Goal, ObstacleSpec, Scenario, SimulationResult, VehicleSpec
from gyroavoid.simulation.scene_io import describe_scenario, scene_from_dict, scene_to_dict
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams
from gyroavoid.visualization import run_figure
from gyroavoid.visualization.figure import MAX_POINTS, _eye, envelope
from gyroavoid.visualization.glyphs import vehicle_glyph


def _run(params, pos, rot, obstacles=(), controls=None, name="drawn"):
    T = len(pos)
    t = np.linspace(0.0, 10.0, T)
    pos = np.asarray(pos, float)[:, None]
    rot = np.asarray(rot, float)[:, None]
    v = VehicleSpec(name="v", params=params, position=pos[0, 0], goal=Goal(pos[-1, 0], None))
    sc = Scenario(name=name, vehicles=[v], obstacles=list(obstacles), duration=10.0, dt=t[1] - t[0])
    C = 4 if isinstance(params, QuadrotorParams) else 10
    u = np.full((T, 1, C), 469.0) if controls is None else np.asarray(controls, float)[:, None]
    return SimulationResult(
        scenario=sc, t=t, position=pos, velocity=np.gradient(pos, t, axis=0), rotation=rot,
        angular_velocity=np.zeros((T, 1, 3)), clearance=np.linalg.norm(pos, axis=2) - 1.0, controls=u,
        force=np.zeros((T, 1, 3)), torque=np.zeros((T, 1, 3)), avoidance_weight=np.zeros((T, 1)),
        lyapunov=np.exp(-t)[:, None] + 1e-9, metrics={})


def _spinning(T):
    s = np.linspace(0.0, 1.0, T)
    ang = 3.0 * np.pi * s
    q = np.stack([np.cos(ang / 2), 0.3 * np.sin(ang / 2), 0 * s, np.sqrt(0.91) * np.sin(ang / 2)], axis=1)
    pos = np.stack([-4 + 8 * s, 2.0 + 0 * s, 0.5 * np.sin(np.pi * s)], axis=1)
    return pos, quat_to_matrix(q)


def _by_gid(ax, gid):
    return [c for c in ax.collections if c.get_gid() == gid]


def test_vehicle_artists_carry_the_recorded_attitude():
    pos, rot = _spinning(801)
    r = _run(QuadrotorParams(), pos, rot)
    fig = run_figure(r)
    ax3 = fig.axes[0]
    drawn = ax3._gyroavoid_vehicles
    assert len(drawn) >= 3
    (axes,) = _by_gid(ax3, "vehicle-axes")
    segs = np.asarray(axes._segments3d)
    assert segs.shape == (3 * len(drawn), 2, 3)
    L = 1.35 * QuadrotorParams().default_shape().bounding_radius
    for n, (i, k, p, R) in enumerate(drawn):
        np.testing.assert_allclose(p, pos[k], atol=1e-12)
        np.testing.assert_allclose(R, rot[k], atol=1e-12)
        for j in range(3):                      # body axis j drawn along R e_j from the vehicle
            a, b = segs[3 * n + j]
            np.testing.assert_allclose(a, pos[k], atol=1e-12)
            np.testing.assert_allclose((b - a) / L, rot[k][:, j], atol=1e-12)
    # the attitudes drawn differ: the instants are not all drawn alike
    assert max(np.abs(d[3] - drawn[0][3]).max() for d in drawn) > 0.5


def test_multirotor_glyph_has_hub_arms_rotors_where_the_params_put_them():
    p = QuadrotorParams()
    v = describe_scenario(Scenario(name="q", vehicles=[VehicleSpec(name="q", params=p, goal=Goal([1, 0, 0]))],
                                   duration=1.0, dt=0.01)).vehicles[0]
    np.testing.assert_allclose(v.rotor_positions, [[0.17, 0, 0], [0, -0.17, 0], [-0.17, 0, 0], [0, 0.17, 0]])
    g = vehicle_glyph(v)
    roles = [pt.role for pt in g.parts]
    assert roles.count("arm") == 4 and roles.count("rotor") == 3 and roles.count("front-rotor") == 1
    assert g.collision == p.default_shape()              # the sphere is kept aside, not drawn as the body
    R = quat_to_matrix([0.9, 0.1, -0.3, 0.3])
    x = np.array([1.0, -2.0, 0.5])
    discs = [pt.mesh.vertices for pt in g.parts if "rotor" in pt.role]
    for q, d in zip(v.rotor_positions, discs):
        centre = (d @ R.T + x).mean(axis=0)
        expected = R @ (q + np.array([0, 0, 0.5 * 0.09 * 0.17])) + x
        np.testing.assert_allclose(centre, expected, atol=1e-9)
        assert np.max(np.linalg.norm(d - d.mean(axis=0), axis=1)) == pytest.approx(np.hypot(0.10, 0.003), rel=1e-6)
    # a saved scene keeps the rotors; an older file without them gets the "+" layout from the sphere
    d = scene_to_dict(Scenario(name="q", vehicles=[VehicleSpec(name="q", params=p, goal=Goal([1, 0, 0]))],
                               duration=1.0, dt=0.01))
    back = scene_from_dict(json.loads(json.dumps(d))).vehicles[0]
    np.testing.assert_allclose(back.rotor_positions, v.rotor_positions)
    del d["vehicles"][0]["rotor_positions"], d["vehicles"][0]["rotor_radius"]
    old = scene_from_dict(d).vehicles[0]
    assert np.linalg.norm(old.rotor_positions, axis=1) == pytest.approx([0.63 * 0.27] * 4)
    # a satellite is drawn as its body, with axes
    sat = describe_scenario(Scenario(name="s", vehicles=[VehicleSpec(name="s", params=SatelliteParams(),
                                                                     goal=Goal([1, 0, 0]))], duration=1, dt=0.01))
    gs = vehicle_glyph(sat.vehicles[0])
    assert gs.kind == "body" and gs.collision is None and sat.vehicles[0].rotor_positions is None


def test_rotor_panel_draws_the_recorded_min_and_max_when_decimated():
    T = 20_001
    pos, rot = _spinning(T)
    rng = np.random.default_rng(3)
    u = 469.0 + 5.0 * rng.standard_normal((T, 4))
    u[7_777, 2] = 157.9          # one-sample spikes that plain decimation would skip
    u[12_345, 0] = 1432.5
    r = _run(QuadrotorParams(), pos, rot, controls=u)
    fig = run_figure(r)
    (ax,) = [a for a in fig.axes if "rotor" in a.get_ylabel()]
    ys = np.concatenate([np.asarray(s)[:, 1] for c in ax.collections if hasattr(c, "get_segments")
                         for s in c.get_segments()])
    assert len(ys) <= 4 * MAX_POINTS + 8           # decimated ...
    assert ys.min() == u.min() == 157.9            # ... and the extremes are exactly those recorded
    assert ys.max() == u.max() == 1432.5
    assert "min and max" in ax.get_title(loc="left")


def test_envelope_keeps_every_window_extreme():
    t = np.arange(1000.0)
    y = np.sin(t) * np.arange(1000)
    idx = np.arange(0, 1000, 37)
    te, ye = envelope(t, y, idx)
    assert len(te) == 2 * len(idx)
    for j, a in enumerate(idx):
        b = idx[j + 1] if j + 1 < len(idx) else 1000
        assert ye[2 * j] == y[a:b].min() and ye[2 * j + 1] == y[a:b].max()


def _path_past_sphere(behind: bool):
    e = _eye()
    u = np.cross([0.0, 0.0, 1.0], e)
    u /= np.linalg.norm(u)
    s = np.linspace(-3.0, 3.0, 601)
    pos = (-2.5 if behind else 2.5) * e[None] + s[:, None] * u[None]
    rot = np.broadcast_to(np.eye(3), (len(s), 3, 3))
    return _run(SatelliteParams(), pos, rot, obstacles=[ObstacleSpec(Sphere(1.0), [0.0, 0.0, 0.0])]), pos, u


def test_a_path_behind_an_obstacle_is_drawn_below_it_and_dashed():
    r, pos, u = _path_past_sphere(behind=True)
    ax3 = run_figure(r).axes[0]
    hidden = _by_gid(ax3, "path-hidden")
    assert len(hidden) == 1
    h = np.asarray(hidden[0]._segments3d).reshape(-1, 3)
    off = np.abs(h @ u)
    assert off.max() < 1.05 and off.min() < 0.05          # just the part the sphere covers ...
    obstacle_z = min(c.get_zorder() for c in ax3.collections if c.get_gid() is None and c.get_zorder() >= 1)
    assert hidden[0].get_zorder() < obstacle_z             # ... drawn before (under) the sphere
    assert hidden[0].get_linestyle()[0][1] is not None     # dashed
    visible = np.asarray(_by_gid(ax3, "path")[0]._segments3d).reshape(-1, 3)
    assert np.abs(visible @ u).min() > 0.9
    r, pos, u = _path_past_sphere(behind=False)
    ax3 = run_figure(r).axes[0]
    assert _by_gid(ax3, "path-hidden") == []


@pytest.mark.parametrize("n_vehicles", [1, 3])
def test_legends_never_cover_an_axes_and_every_panel_is_explained(n_vehicles):
    from _viz_helpers import synthetic_run

    r = synthetic_run(duration=4.0, n_vehicles=n_vehicles)
    fig = run_figure(r)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = list(fig.legends) + [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    assert len(legends) >= 2
    for leg in legends:
        lb = leg.get_window_extent(renderer)
        for ax in fig.axes:
            ab = ax.get_window_extent(renderer)
            overlap_w = min(lb.x1, ab.x1) - max(lb.x0, ab.x0)
            overlap_h = min(lb.y1, ab.y1) - max(lb.y0, ab.y0)
            assert overlap_w <= 0.5 or overlap_h <= 0.5, (leg.get_texts()[0].get_text(), ax.get_ylabel())
        assert lb.x0 >= 0 and lb.y0 >= 0 and lb.x1 <= fig.bbox.width and lb.y1 <= fig.bbox.height
    for ax in fig.axes[1:]:
        assert len(ax.get_title(loc="left")) > 8, ax.get_ylabel()
        tb = ax._left_title.get_window_extent(renderer)           # the caption is not cut by the page
        assert tb.x0 >= 0 and tb.x1 <= fig.bbox.width, ax.get_title(loc="left")


def test_the_fleet_figure_explains_its_clearance_gaps_inside_the_page():
    """paper-fleet: the clearance curves start only when something is within the detection range;
    the caption says so, and fits the page (a longer wording ran off it)."""
    from gyroavoid.scenarios import load_builtin
    from gyroavoid.simulation import simulate

    r = simulate(load_builtin("paper-fleet"))
    assert np.isinf(np.asarray(r.clearance)[0]).any()             # gaps: nothing in range at the start
    fig = run_figure(r)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    (ax,) = [a for a in fig.axes if a.get_title(loc="left").startswith("clearance")]
    assert "within detection range" in ax.get_title(loc="left")
    tb = ax._left_title.get_window_extent(renderer)
    assert tb.x0 >= 0 and tb.x1 <= fig.bbox.width


def test_collision_sphere_option_draws_the_shape_about_each_drawn_instant_in_figure_and_animation():
    """``show_collision`` (``--collision-sphere`` on run, show and animate): the multirotor's
    collision sphere as a wireframe about the vehicle at every drawn instant (figure) and at the
    frame's sample (animation); nothing of it without the option, nothing for a satellite."""
    from gyroavoid.visualization.animation import _AnimatedScene

    pos, rot = _spinning(401)
    r = _run(QuadrotorParams(), pos, rot)
    radius = QuadrotorParams().default_shape().radius
    ax3 = run_figure(r, show_collision=True).axes[0]
    (coll,) = _by_gid(ax3, "collision-shape")
    pts = np.asarray(coll._segments3d).reshape(-1, 3)
    centres = np.array([p for (_, _, p, _) in ax3._gyroavoid_vehicles])
    d = np.linalg.norm(pts[:, None, :] - centres[None, :, :], axis=2).min(axis=1)
    np.testing.assert_allclose(d, radius, rtol=0.02)        # every wire point on a sphere about an instant
    assert not _by_gid(run_figure(r).axes[0], "collision-shape")
    sat = _run(SatelliteParams(), pos, rot)
    assert not _by_gid(run_figure(sat, show_collision=True).axes[0], "collision-shape")

    scene = _AnimatedScene(r, (320, 240), 1.0, 0.05, show_collision=True)
    scene.frame(float(r.t[200]))
    seg = np.asarray(scene.coll._segments3d).reshape(-1, 3)
    np.testing.assert_allclose(np.linalg.norm(seg - pos[200], axis=1), radius, rtol=0.02)
    assert _AnimatedScene(r, (320, 240), 1.0, 0.05).coll is None


def test_collision_sphere_flag_on_run_show_and_animate():
    from gyroavoid.cli import build_parser

    p = build_parser()
    for argv in (["run", "paper-quadrotor"], ["show", "d"], ["animate", "d"]):
        assert p.parse_args(argv + ["--collision-sphere"]).collision_sphere is True
        assert p.parse_args(argv).collision_sphere is False


def test_animation_frames_draw_the_vehicle_at_the_recorded_pose():
    """Each animation frame draws the body axes along R e_j from the recorded position of the
    frame's sample, and the vehicle's triangles are its glyph moved by that pose."""
    from gyroavoid.visualization.animation import _AnimatedScene

    pos, rot = _spinning(401)
    r = _run(QuadrotorParams(), pos, rot)
    scene = _AnimatedScene(r, (320, 240), 1.0, 0.05)
    for k in (0, 137, 400):
        scene.frame(float(r.t[k]))
        segs = np.asarray(scene.triad._segments3d)
        L = scene.triad_len[0]
        for j in range(3):
            np.testing.assert_allclose(segs[j, 0], pos[k], atol=1e-12)
            np.testing.assert_allclose((segs[j, 1] - segs[j, 0]) / L, rot[k][:, j], atol=1e-12)
        drawn = np.asarray(scene.bodies._faces).reshape(-1, 3)      # the front faces drawn this frame (mpl 3.11 attribute)
        expect = (scene.local[0] @ rot[k].T + pos[k]).reshape(-1, 3)  # the glyph at the recorded pose
        assert len(drawn) > 0
        dmin = np.linalg.norm(drawn[:, None, :] - expect[None, :, :], axis=2).min(axis=1)
        assert dmin.max() < 1e-9


def test_animation_trails_behind_an_obstacle_are_dashed():
    """The animation's trails are depth-honest as the figure's paths: the part of a path behind a
    sphere (from the camera) is a dashed, fainter run; a path in front has none."""
    from gyroavoid.visualization.animation import _AnimatedScene

    r, pos, u = _path_past_sphere(behind=True)
    scene = _AnimatedScene(r, (320, 240), 1.0, 0.05)
    scene.frame(float(r.t[-1]))
    hidden = [(a0, a1, line) for (_, a0, a1, line) in scene.trail_runs if line.get_gid() == "trail-hidden"]
    assert len(hidden) == 1
    a0, a1, line = hidden[0]
    x, y, z = line.get_data_3d()
    off = np.abs(np.stack([x, y, z], axis=1) @ u)
    assert off.min() < 0.05 and off.max() < 1.1          # the part the unit sphere covers, and nothing else
    assert line.get_linestyle() != "-" and line.get_alpha() < 1.0
    for (_, b0, b1, ln) in scene.trail_runs:
        if ln.get_gid() == "trail":
            px, py, pz = ln.get_data_3d()
            assert np.abs(np.stack([px, py, pz], axis=1) @ u).min() > 0.85
    r, pos, u = _path_past_sphere(behind=False)
    scene = _AnimatedScene(r, (320, 240), 1.0, 0.05)
    assert all(ln.get_gid() == "trail" for (_, _, _, ln) in scene.trail_runs)
