"""Mesh obstacles (issue 18): the convex pieces cover the mesh, the cache, errors, scene.json.

Coverage is measured against the mesh itself, not the decomposition: inside-ness of the mesh by
the generalised winding number (exact for a closed mesh), inside-ness of the pieces by their
hulls' half-spaces (scipy), on 20 000 uniform samples of the bounding box; surface distance
from the pieces' vertices to the mesh surface by nearest points on the triangles.
"""
from __future__ import annotations

import json
import shutil
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("trimesh")
pytest.importorskip("coacd")

from scipy.spatial import ConvexHull as Hull  # noqa: E402

from gyroavoid.errors import ScenarioError  # noqa: E402
from gyroavoid.geometry.mesh import (MeshError, cache_path, convex_pieces, extruded_polygon,  # noqa: E402
                                     read_mesh, write_stl)
from gyroavoid.scenarios import load_scenario, loads_scenario  # noqa: E402
from gyroavoid.simulation.scene_io import describe_scenario, scene_from_dict, scene_to_dict  # noqa: E402

MESHES = Path(str(resources.files("gyroavoid.scenarios").joinpath("builtin"))) / "meshes"


def winding_number(v, f, p):
    """Generalised winding number of points p (S, 3) w.r.t. the closed mesh (v, f): 1 inside, 0 outside
    (Jacobson et al. 2013: sum of the triangles' signed solid angles / 4π)."""
    a = v[f[:, 0]][None] - p[:, None]
    b = v[f[:, 1]][None] - p[:, None]
    c = v[f[:, 2]][None] - p[:, None]
    la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
    det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", b, c) * la
           + np.einsum("ijk,ijk->ij", c, a) * lb)
    return (2.0 * np.arctan2(det, den)).sum(axis=1) / (4.0 * np.pi)


def point_triangle_distance(p, tri):
    """Distance from each point p (S, 3) to the nearest of the triangles tri (F, 3, 3): sampled
    barycentric grid of 40 x 40 points per triangle plus vertices (upper bound, ≤ 1/40 of an edge)."""
    n = 40
    u, w = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    keep = u + w <= 1.0
    u, w = u[keep], w[keep]
    pts = (tri[:, None, 0] * (1 - u - w)[None, :, None] + tri[:, None, 1] * u[None, :, None]
           + tri[:, None, 2] * w[None, :, None]).reshape(-1, 3)
    from scipy.spatial import cKDTree
    d, _ = cKDTree(pts).query(p)
    return d


@pytest.mark.parametrize("name, missed_max, extra_max", [("u-trap", 0.002, 0.002), ("arch", 0.002, 0.02)])
def test_pieces_cover_the_mesh(name, missed_max, extra_max):
    """Volume: the pieces leave out < 0.2 % of the mesh's volume and add < extra_max of it (the arch's
    round opening is bridged by hulls); surface: every piece vertex lies within 5 % of the bounding
    box diagonal of the mesh surface (CoACD's threshold, 0.05)."""
    dec = convex_pieces(MESHES / f"{name}.stl")
    v, f = dec.vertices, dec.faces
    lo, hi = v.min(axis=0), v.max(axis=0)
    box = float(np.prod(hi - lo))
    p = np.random.default_rng(0).uniform(lo, hi, (20000, 3))
    in_mesh = winding_number(v, f, p) > 0.5
    in_pieces = np.zeros(len(p), bool)
    for q in dec.pieces:
        h = Hull(q)
        in_pieces |= (p @ h.equations[:, :3].T + h.equations[:, 3] <= 1e-9).all(axis=1)
    vol = in_mesh.mean() * box
    missed = (in_mesh & ~in_pieces).mean() * box
    extra = (in_pieces & ~in_mesh).mean() * box
    assert abs(vol - abs(float(np.sum(np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])))) / 6.0)) \
        < 0.02 * vol   # the sampler agrees with the mesh's exact volume (divergence theorem)
    assert missed <= missed_max * vol, (missed, vol)
    assert extra <= extra_max * vol, (extra, vol)
    diag = float(np.linalg.norm(hi - lo))
    verts = np.vstack(dec.pieces)
    outside = winding_number(v, f, verts) < 0.5
    dist = point_triangle_distance(verts[outside], v[f]) if outside.any() else np.zeros(1)
    assert dist.max() <= 0.05 * diag, (dist.max(), diag)


def test_u_trap_pieces_tile_its_volume():
    """The U is three boxes: the pieces' hull volumes add up to the mesh volume 2.64 m³ within 1 %."""
    dec = convex_pieces(MESHES / "u-trap.stl")
    total = sum(Hull(q).volume for q in dec.pieces)
    assert total == pytest.approx(2.64, rel=0.01)


def test_cache_is_keyed_by_content_and_parameters(tmp_path):
    src = MESHES / "u-trap.stl"
    f = tmp_path / "u.stl"
    shutil.copy(src, f)
    a = convex_pieces(f)
    cache = cache_path(f)
    assert cache.is_file() and cache.parent == tmp_path
    b = convex_pieces(f)                       # from the cache: identical pieces
    assert len(a.pieces) == len(b.pieces) and all(np.array_equal(x, y) for x, y in zip(a.pieces, b.pieces))
    assert cache_path(f, threshold=0.1) != cache
    v, faces = extruded_polygon([(0, 0), (1, 0), (1, 1), (0, 1)], 1.0)
    write_stl(f, v, faces)                     # new content: new key, the old cache is not used
    assert cache_path(f) != cache
    c = convex_pieces(f)
    assert len(c.pieces) == 1 and Hull(c.pieces[0]).volume == pytest.approx(1.0, rel=1e-6)


def test_extruded_polygon_is_closed_and_outward():
    import trimesh
    v, f = extruded_polygon([(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)], 0.5)   # an L, 3 m²
    m = trimesh.Trimesh(v, f, process=False)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(1.5, rel=1e-12)


def _scenario_text(obstacle: str) -> str:
    return f"""
name = "m"
duration = 1.0
dt = 0.01
[[vehicles]]
name = "q"
model = "quadrotor"
position = [-4.0, 0.0, 1.0]
goal = {{ position = [4.0, 0.0, 1.0] }}
[[obstacles]]
{obstacle}
"""


@pytest.mark.parametrize("content, message", [
    (None, "mesh file not found"),
    (b"solid nothing\nendsolid nothing\n", "has no triangles"),
    (b"\x00\x01garbage", ""),
])
def test_bad_mesh_file_is_a_one_line_error(tmp_path, content, message):
    f = tmp_path / "bad.stl"
    if content is not None:
        f.write_bytes(content)
    with pytest.raises(ScenarioError) as err:
        loads_scenario(_scenario_text('type = "mesh"\nfile = "bad.stl"'), base_dir=tmp_path)
    text = str(err.value)
    assert "\n" not in text and "obstacles[0].file" in text and message in text


def test_bad_mesh_fields(tmp_path):
    shutil.copy(MESHES / "u-trap.stl", tmp_path / "u.stl")
    for extra, field in [('file = "u.xyz"', "obstacles[0].file"), ('file = "u.stl"\nscale = -1', "obstacles[0].scale"),
                         ('file = "u.stl"\nradius = 1', "obstacles[0].radius")]:
        with pytest.raises(ScenarioError) as err:
            loads_scenario(_scenario_text('type = "mesh"\n' + extra), base_dir=tmp_path)
        assert field in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(MeshError):
        read_mesh(tmp_path / "missing.obj")


def test_mesh_pose_scale_and_pieces_as_convex_obstacles(tmp_path):
    """Pieces are placed by x = R (s ⊙ x_file) + p; their bounding spheres are tight (re-centred)."""
    shutil.copy(MESHES / "u-trap.stl", tmp_path / "u.stl")
    sc = loads_scenario(_scenario_text('type = "mesh"\nfile = "u.stl"\nscale = 0.5\nposition = [1.0, 2.0, -0.25]\n'
                                       'attitude = [0.7071067811865476, 0.0, 0.0, 0.7071067811865476]'),
                        base_dir=tmp_path)
    dec = convex_pieces(tmp_path / "u.stl")
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    world = np.vstack([o.position + (o.attitude @ o.shape.points.T).T for o in sc.obstacles])
    expect = np.vstack([(R @ (0.5 * q).T).T + [1.0, 2.0, -0.25] for q in dec.pieces])
    assert np.allclose(world, expect, atol=1e-9)
    assert all(o.shape.type_name == "convex" and o.group == "u" for o in sc.obstacles)
    assert all(np.allclose(o.shape.points.mean(axis=0), 0.0, atol=1e-12) for o in sc.obstacles)   # re-centred


def test_scene_json_round_trip_keeps_pieces_and_group():
    sc = load_scenario("mesh-arch")
    d = json.loads(json.dumps(scene_to_dict(sc)))
    back = scene_from_dict(d)
    assert len(back.obstacles) == len(sc.obstacles) >= 2
    assert [o.group for o in back.obstacles] == ["arch"] * (len(sc.obstacles) - 1) + [""]   # pieces, ground
    for a, b in zip(describe_scenario(sc).obstacles, back.obstacles):
        assert b.group == a.group and b.name == a.name and b.shape.type_name == a.shape.type_name
        if a.group:
            assert np.array_equal(np.asarray(a.shape.points), np.asarray(b.shape.points))
        assert np.allclose(a.position, b.position) and np.allclose(a.attitude, b.attitude)


@pytest.mark.parametrize("name, clearance, arrive_by", [("mesh-u-trap", 0.1, 25.0), ("mesh-arch", 0.7, 14.0)])
def test_mesh_scenes_fly_to_the_goal_without_collision(name, clearance, arrive_by, tmp_path):
    """The README's mesh scenes (measured with the gentle turn: U 0.135 m, at the goal at 21.3 s;
    arch 0.735 m, 12.7 s; with the previous k_g = 10 m U 0.434 m, 18.2 s); the arch is flown
    through its opening (|y| < 0.3 m and z < 2.1 m where x = 0), and the saved run reads back
    with its pieces (scene.json)."""
    from gyroavoid.simulation import simulate
    from gyroavoid.simulation.scene_io import load_run
    sc = load_scenario(name)
    res = simulate(sc)
    m = res.metrics["vehicles"][0]
    assert not m["collided"] and m["min_clearance_m"] > clearance
    assert m["time_to_goal_s"] is not None and m["time_to_goal_s"] < arrive_by
    p = res.position[:, 0]
    if name == "mesh-arch":
        k = int(np.argmin(np.abs(p[:, 0])))
        assert abs(p[k, 1]) < 0.3 and p[k, 2] < 2.1
    res.save(tmp_path / "run")
    back = load_run(tmp_path / "run")
    assert [o.group for o in back.scenario.obstacles] == [o.group for o in sc.obstacles]
