"""The per-run figure (PNG/PDF/SVG, headless) and the shape meshes it draws."""
from __future__ import annotations

import math

import matplotlib.image as mpimg
import numpy as np
import pytest
from matplotlib.figure import Figure

from gyroavoid.geometry import (Box, Capsule, ConvexHull, Cylinder, Ellipsoid, Sphere, hexagonal_prism,
                                quat_to_matrix)
from gyroavoid.simulation import Environment, Goal, ObstacleSpec, Scenario, SimulationResult, VehicleSpec, simulate
from gyroavoid.vehicles import QuadrotorParams, SatelliteParams
from gyroavoid.visualization import run_figure, save_run_figure, shape_mesh, sphere_wireframe
from gyroavoid.visualization.figure import FIGSIZE

ROT = quat_to_matrix([0.8, 0.3, -0.4, 0.3])
ROT2 = quat_to_matrix([0.6, -0.2, 0.5, 0.6])


def _all_shapes_scenario() -> Scenario:
    sat = VehicleSpec(name="sat", params=SatelliteParams(), goal=Goal(np.zeros(3), np.eye(3), 0.01),
                      position=[-3.0, 0.4, 0.1], attitude=ROT)
    obstacles = [
        ObstacleSpec(Sphere(0.6), [-1.6, 0.0, 0.0], name="sphere"),
        ObstacleSpec(Box((0.6, 0.8, 0.5)), [-1.0, 1.8, 0.5], ROT2, name="box"),
        ObstacleSpec(Cylinder(0.3, 1.2), [0.5, -1.5, 0.0], ROT, name="cylinder"),
        ObstacleSpec(Capsule(0.25, 0.8), [-2.5, -1.8, -0.6], name="capsule"),
        ObstacleSpec(Ellipsoid((0.5, 0.3, 0.2)), [1.5, 1.0, -0.5], ROT2, name="ellipsoid"),
        ObstacleSpec(hexagonal_prism(0.5, 0.15), [1.0, 0.0, 1.4], ROT, appears_at=1.0, name="mirror"),
    ]
    return Scenario(name="all shapes", vehicles=[sat], obstacles=obstacles, duration=2.0, dt=0.01,
                    environment=Environment(orbit_rate=0.0011))


def _three_vehicle_scenario() -> Scenario:
    starts = [[-2.5, 0.0, 0.0], [2.5, 0.2, 0.0], [0.0, -2.5, 0.3]]
    goals = [[2.5, 0.0, 0.0], [-2.5, 0.0, 0.0], [0.0, 2.5, 0.0]]
    vehicles = [
        VehicleSpec(name=f"sat{i}", params=SatelliteParams(), goal=Goal(goals[i], None if i == 2 else np.eye(3)),
                    position=starts[i])
        for i in range(3)
    ]
    return Scenario(name="three satellites", vehicles=vehicles,
                    obstacles=[ObstacleSpec(Sphere(0.5), [0.0, 0.0, 0.0])], duration=2.0, dt=0.01)


@pytest.fixture(scope="module")
def shapes_result() -> SimulationResult:
    return simulate(_all_shapes_scenario())


@pytest.fixture(scope="module")
def fleet_result() -> SimulationResult:
    return simulate(_three_vehicle_scenario())


def _synthetic(N: int, T: int, obstacles=(), params=None, attitude=True) -> SimulationResult:
    """A made-up result (no simulation): N vehicles circling, to test the drawing alone."""
    params = params or SatelliteParams()
    vehicles = [VehicleSpec(name=f"v{i:03d}", params=params,
                            goal=Goal([0.0, 0.0, 0.1 * i], np.eye(3) if attitude else None))
                for i in range(N)]
    sc = Scenario(name=f"synthetic {N}", vehicles=vehicles, obstacles=obstacles, duration=max(T - 1, 1) * 0.01,
                  dt=0.01)
    t = np.arange(T) * 0.01
    ph = 2 * np.pi * np.arange(N) / max(N, 1)
    s = t[:, None] / max(t[-1], 1e-9)
    r = 3.0 * (1 - s)
    pos = np.stack([r * np.cos(ph + 3 * s), r * np.sin(ph + 3 * s), 0.1 * np.arange(N) + 0 * s], axis=2)
    vel = np.gradient(pos, t, axis=0) if T > 1 else np.zeros_like(pos)
    rot = np.broadcast_to(np.eye(3), (T, N, 3, 3)).copy()
    C = 10
    u = np.sin(t[:, None, None] * np.arange(1, C + 1)) * np.ones((1, N, 1))
    w = ((s > 0.3) & (s < 0.6)).astype(float) * np.ones((1, N))
    return SimulationResult(
        scenario=sc, t=t, position=pos, velocity=vel, rotation=rot, angular_velocity=np.zeros((T, N, 3)),
        clearance=np.full((T, N), np.inf) if not obstacles else np.linalg.norm(pos, axis=2) - 0.5,
        controls=u, force=np.zeros((T, N, 3)), torque=np.zeros((T, N, 3)), avoidance_weight=w,
        lyapunov=np.exp(-t)[:, None] * np.ones((1, N)), metrics={})


def _check_png(path, dpi):
    img = mpimg.imread(path)
    assert img.shape[0] == round(FIGSIZE[1] * dpi)
    assert img.shape[1] == round(FIGSIZE[0] * dpi)
    assert img[..., :3].std() > 0.05          # not blank
    # not just one colour either: many distinct colours (shaded surfaces, lines, text)
    q = (img[::4, ::4, :3] * 31).astype(int)
    assert len(np.unique(q.reshape(-1, 3), axis=0)) > 50
    return img


# ----------------------------------------------------------------------------- figure files


def test_png_all_shapes(shapes_result, tmp_path):
    out = save_run_figure(shapes_result, tmp_path / "run.png", dpi=80)
    assert out == tmp_path / "run.png" and out.exists()
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    _check_png(out, 80)
    assert not list(tmp_path.glob("*.tmp"))


def test_png_default_dpi_three_vehicles(fleet_result, tmp_path):
    out = save_run_figure(fleet_result, tmp_path / "sub" / "fleet.png")
    _check_png(out, 110)


def test_pdf_and_svg(shapes_result, tmp_path):
    pdf = save_run_figure(shapes_result, tmp_path / "run.pdf")
    assert pdf.read_bytes()[:5] == b"%PDF-"
    svg = save_run_figure(shapes_result, tmp_path / "run.svg")
    head = svg.read_bytes()[:400]
    assert head.startswith(b"<?xml") and b"<svg" in svg.read_bytes()[:2000]
    # fmt wins over the suffix
    other = save_run_figure(shapes_result, tmp_path / "run.figure", fmt="svg")
    assert other.read_bytes().startswith(b"<?xml")
    with pytest.raises(ValueError, match="fmt"):
        save_run_figure(shapes_result, tmp_path / "run.gif", fmt="gif")


def test_run_figure_panels(shapes_result, fleet_result):
    fig = run_figure(shapes_result)
    assert isinstance(fig, Figure)
    labels = [ax.get_ylabel() for ax in fig.axes if ax.name != "3d"]
    assert len(labels) == 6                                    # attitude goal → attitude panel
    assert any("attitude" in lb for lb in labels)
    assert any("thrust [N]" in lb for lb in labels)
    ax3 = [ax for ax in fig.axes if ax.name == "3d"][0]
    assert "x [m]" in ax3.get_xlabel() and "z [m]" in ax3.get_zlabel()
    assert any("appears at t=1 s" in txt.get_text() for txt in ax3.texts)
    # equal axis scales: box aspect proportional to the axis ranges
    ranges = np.array([np.ptp(ax3.get_xlim()), np.ptp(ax3.get_ylim()), np.ptp(ax3.get_zlim())])
    aspect = np.asarray(ax3.get_box_aspect())
    np.testing.assert_allclose(aspect / aspect.max(), ranges / ranges.max(), rtol=1e-6)
    assert "all shapes" in fig._suptitle.get_text()

    fig = run_figure(fleet_result)
    # the panels' legend is one figure legend above them (never on the data)
    names = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert {"sat0", "sat1", "sat2"} <= set(names)


def test_no_attitude_goal_no_obstacles_quadrotor(tmp_path):
    res = _synthetic(2, 300, params=QuadrotorParams(), attitude=False)
    fig = run_figure(res)
    labels = [ax.get_ylabel() for ax in fig.axes if ax.name != "3d"]
    assert len(labels) == 5 and not any("attitude" in lb for lb in labels)
    assert any("rotor" in lb for lb in labels)
    _check_png(save_run_figure(res, tmp_path / "q.png", dpi=60), 60)


def test_large_fleet_without_legends(tmp_path):
    res = _synthetic(60, 1500, obstacles=[ObstacleSpec(Sphere(0.5))])
    fig = run_figure(res)
    series = [ax for ax in fig.axes if ax.name != "3d"]
    assert all(ax.get_legend() is None for ax in series)
    _check_png(save_run_figure(res, tmp_path / "fleet.png", dpi=60), 60)


def test_long_run_draws_a_bounded_number_of_points(tmp_path, monkeypatch):
    """A long run's time series are drawn from at most MAX_POINTS samples per line (no wall-clock
    bound: the time it takes is measured by the benchmarks). Counted: the points of every line
    handed to matplotlib's LineCollection."""
    import gyroavoid.visualization.figure as figure_mod
    res = _synthetic(1, 8000, obstacles=[ObstacleSpec(Sphere(1.0), [1.0, 0.0, 0.0])])
    counts = []
    real = figure_mod.LineCollection

    def counting(lines, *args, **kw):
        counts.extend(len(line) for line in lines)
        return real(lines, *args, **kw)

    monkeypatch.setattr(figure_mod, "LineCollection", counting)
    _check_png(save_run_figure(res, tmp_path / "long.png", dpi=60), 60)
    assert counts and max(counts) <= figure_mod.MAX_POINTS + 2 < 8000


# ----------------------------------------------------------------------------- meshes


def _local(mesh, p, R):
    return (mesh.vertices - p) @ R


def _closed_and_outward(mesh, volume, rtol):
    f = mesh.triangles
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    directed = set(map(tuple, e))
    assert len(directed) == len(e)                             # no edge used twice the same way
    assert all((b, a) in directed for a, b in e)               # every edge shared → closed
    P = mesh.polygons()
    vol = np.einsum("ij,ij->i", P[:, 0], np.cross(P[:, 1], P[:, 2])).sum() / 6.0
    assert vol > 0                                             # outward normals
    assert vol == pytest.approx(volume, rel=rtol)


P0 = np.array([1.0, -2.0, 0.5])


def test_sphere_mesh():
    m = shape_mesh(Sphere(0.7), P0, ROT, resolution=24)
    np.testing.assert_allclose(np.linalg.norm(m.vertices - P0, axis=1), 0.7, atol=1e-12)
    _closed_and_outward(m, 4 / 3 * math.pi * 0.7 ** 3, 0.05)
    assert len(m.edges) == 0 and len(m.wire) > 0


def test_ellipsoid_mesh():
    a = np.array([0.5, 0.3, 0.2])
    m = shape_mesh(Ellipsoid(tuple(a)), P0, ROT)
    q = _local(m, P0, ROT)
    np.testing.assert_allclose(((q / a) ** 2).sum(axis=1), 1.0, atol=1e-12)
    _closed_and_outward(m, 4 / 3 * math.pi * a.prod(), 0.05)


def test_box_mesh():
    size = np.array([0.6, 0.8, 0.5])
    m = shape_mesh(Box(tuple(size)), P0, ROT)
    q = _local(m, P0, ROT)
    h = size / 2
    assert np.all(np.abs(q) <= h + 1e-12)                      # inside
    assert np.all(np.isclose(np.abs(q), h).any(axis=1))        # on the boundary
    assert len(m.vertices) == 8 and len(m.triangles) == 12 and len(m.edges) == 12
    _closed_and_outward(m, size.prod(), 1e-9)
    # the sharp edges are the 12 box edges: each parallel to one axis with its full length
    seg = m.edge_segments()
    d = np.abs((seg[:, 1] - seg[:, 0]) @ ROT)
    assert sorted(np.round(d.max(axis=1), 9)) == sorted(np.round(np.repeat(size, 4), 9))


def test_cylinder_mesh():
    r, L = 0.3, 1.2
    m = shape_mesh(Cylinder(r, L), P0, ROT)
    q = _local(m, P0, ROT)
    rad = np.hypot(q[:, 0], q[:, 1])
    on_side = np.isclose(rad, r) & (np.abs(q[:, 2]) <= L / 2 + 1e-12)
    on_cap = np.isclose(np.abs(q[:, 2]), L / 2) & (rad <= r + 1e-12)
    assert np.all(on_side | on_cap)
    assert np.isclose(q[:, 2].max(), L / 2) and np.isclose(q[:, 2].min(), -L / 2)
    _closed_and_outward(m, math.pi * r * r * L, 0.03)
    assert len(m.edges) == 2 * 24                              # the two rims


def test_capsule_mesh():
    r, L = 0.25, 0.8
    m = shape_mesh(Capsule(r, L), P0, ROT)
    q = _local(m, P0, ROT)
    zc = np.clip(q[:, 2], -L / 2, L / 2)                       # nearest point of the core segment
    d = np.linalg.norm(q - np.stack([0 * zc, 0 * zc, zc], 1), axis=1)
    np.testing.assert_allclose(d, r, atol=1e-12)
    assert np.isclose(q[:, 2].max(), L / 2 + r)
    _closed_and_outward(m, math.pi * r * r * L + 4 / 3 * math.pi * r ** 3, 0.05)


def test_convex_hull_mesh():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(40, 3))
    hull = ConvexHull(pts)
    m = shape_mesh(hull, P0, ROT)
    q = _local(m, P0, ROT)
    # every mesh vertex is one of the points, and every point is inside the mesh
    assert np.min(np.linalg.norm(q[:, None] - pts[None], axis=2), axis=1).max() < 1e-12
    n = m.normals()
    c = m.polygons()[:, 0]
    world_pts = pts @ ROT.T + P0
    assert np.all(np.einsum("fj,pfj->pf", n, world_pts[:, None] - c[None]) <= 1e-9)
    from scipy.spatial import ConvexHull as H
    _closed_and_outward(m, H(pts).volume, 1e-9)

    prism = shape_mesh(hexagonal_prism(0.5, 0.15), P0, ROT)
    assert len(prism.vertices) == 12 and len(prism.edges) == 18   # 6 + 6 rim edges + 6 vertical
    _closed_and_outward(prism, 3 * math.sqrt(3) / 2 * 0.25 * 0.15, 1e-9)


def test_mesh_outputs_for_plotly_and_resolution():
    m = shape_mesh(Sphere(1.0), resolution=12)
    kw = m.plotly_kwargs()
    assert set(kw) == {"x", "y", "z", "i", "j", "k"} and len(kw["i"]) == len(m.triangles)
    assert len(shape_mesh(Sphere(1.0), resolution=32).vertices) > len(m.vertices)
    with pytest.raises(TypeError):
        shape_mesh(object())
    ws = sphere_wireframe([1.0, 2.0, 3.0], 2.0)
    np.testing.assert_allclose(np.linalg.norm(ws.reshape(-1, 3) - [1, 2, 3], axis=1), 2.0, atol=1e-12)
