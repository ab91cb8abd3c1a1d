"""Triangle-mesh obstacles: read a mesh file, split it into convex pieces, cache the pieces.

The controller (eqs. 5–8) and the compiled distance kernels work with convex shapes. A mesh
obstacle (STL, OBJ or PLY, read with trimesh) is therefore replaced by an approximate convex
decomposition — CoACD (Wei et al., SIGGRAPH 2022, the ``coacd`` package) — whose pieces become
:class:`~gyroavoid.geometry.shapes.ConvexHull` obstacles measured by GJK/EPA in the compiled loop
(geometry/gjk.py). What that means for the guarantees is in docs/meshes.md.

Decompositions take seconds, so they are cached beside the mesh file:
``<file>.pieces-<sha256 of the file, 16 hex>-<hash of the parameters, 8 hex>.npz`` holding the
pieces in the mesh file's own frame and units (before ``scale``: a positive diagonal scaling
keeps a convex piece convex and the cover a cover, so the scale is applied after loading).
A cache that cannot be written (read-only folder) is skipped; a cache that cannot be read is
recomputed. A file whose content changes gets a new hash, so a stale cache is never used.

Errors (missing file, unknown format, no triangles, non-finite vertices, a decomposition that
fails) raise :class:`MeshError`, a ValueError with a one-line message; the scenario loader
turns it into a ScenarioError naming the field.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["MeshError", "MESH_FORMATS", "Decomposition", "DEFAULT_THRESHOLD", "read_mesh", "file_digest",
           "decompose", "convex_pieces", "cache_path", "extruded_polygon", "write_stl"]

MESH_FORMATS = ("stl", "obj", "ply")
DEFAULT_THRESHOLD = 0.05   # CoACD concavity threshold, as a fraction of the mesh's bounding-box diagonal
_CACHE_VERSION = 1


class MeshError(ValueError):
    """A mesh file that cannot be used (one-line message)."""


@dataclass(frozen=True, eq=False)
class Decomposition:
    """Convex pieces of a mesh, in the mesh file's frame and units.

    vertices (V, 3) float and faces (F, 3) int: the mesh as read; pieces: list of (P_k, 3)
    arrays, each the points of one convex piece (its hull is the piece).
    """

    vertices: np.ndarray
    faces: np.ndarray
    pieces: tuple[np.ndarray, ...]


def file_digest(path: str | os.PathLike) -> str:
    """SHA-256 of the file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) float, faces (F, 3) int) of an STL/OBJ/PLY file, all parts merged.

    Raises MeshError (missing file, unknown extension, unreadable, no triangles, non-finite)."""
    p = Path(path)
    ext = p.suffix.lower().lstrip(".")
    if ext not in MESH_FORMATS:
        raise MeshError(f"mesh file {p.name!r}: unknown format {p.suffix or '(no extension)'!r}; "
                        f"known: {', '.join('.' + e for e in MESH_FORMATS)}")
    if not p.is_file():
        raise MeshError(f"mesh file not found: {p}")
    try:
        import trimesh
    except ImportError:  # pragma: no cover - trimesh is in the mesh extra
        raise MeshError("mesh obstacles need trimesh: pip install 'gyroavoid[mesh]'") from None
    try:
        loaded = trimesh.load(str(p), file_type=ext, force="mesh", process=True)
    except Exception as err:  # trimesh raises many kinds for malformed files
        msg = " ".join(str(err).split())[:120] or type(err).__name__
        raise MeshError(f"mesh file {p.name!r}: cannot be read as {ext.upper()} ({msg})") from None
    v = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
    f = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    if f.shape[0] == 0 or v.shape[0] < 4:
        raise MeshError(f"mesh file {p.name!r}: has no triangles")
    if not np.all(np.isfinite(v)):
        raise MeshError(f"mesh file {p.name!r}: has non-finite vertex coordinates")
    extent = v.max(axis=0) - v.min(axis=0)
    if np.any(extent <= 1e-12 * max(1.0, float(np.abs(v).max()))):
        raise MeshError(f"mesh file {p.name!r}: is flat (no volume), extent {extent.tolist()}")
    return v, f


def _params_key(threshold: float, max_pieces: int) -> str:
    blob = json.dumps({"v": _CACHE_VERSION, "method": "coacd", "threshold": float(threshold),
                       "max_pieces": int(max_pieces), "seed": 0}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:8]


def cache_path(path: str | os.PathLike, threshold: float = DEFAULT_THRESHOLD, max_pieces: int = -1,
               digest: str | None = None) -> Path:
    """Where the decomposition of ``path`` with these parameters is cached (beside the file)."""
    p = Path(path)
    digest = digest or file_digest(p)
    return p.with_name(f"{p.name}.pieces-{digest[:16]}-{_params_key(threshold, max_pieces)}.npz")


def decompose(vertices: np.ndarray, faces: np.ndarray, threshold: float = DEFAULT_THRESHOLD,
              max_pieces: int = -1) -> list[np.ndarray]:
    """CoACD convex pieces of a triangle mesh: list of (P_k, 3) point arrays (same units).

    threshold: concavity allowed per piece, fraction of the bounding-box diagonal (CoACD's
    ``threshold``, 0.01–1); max_pieces: at most this many pieces (−1: no limit). Seed 0."""
    try:
        import coacd
    except ImportError:  # pragma: no cover - coacd is in the mesh extra
        raise MeshError("convex decomposition needs coacd: pip install 'gyroavoid[mesh]'") from None
    coacd.set_log_level("error")
    try:
        parts = coacd.run_coacd(coacd.Mesh(np.asarray(vertices, float), np.asarray(faces, np.int64)),
                                threshold=float(threshold), max_convex_hull=int(max_pieces), seed=0)
    except Exception as err:
        raise MeshError(f"convex decomposition failed: {' '.join(str(err).split())[:120]}") from None
    pieces = [np.asarray(pv, float).reshape(-1, 3) for pv, _ in parts]
    pieces = [q for q in pieces if q.shape[0] >= 4 and _has_volume(q)]
    if not pieces:
        raise MeshError("convex decomposition returned no piece with volume")
    return pieces


def _has_volume(points: np.ndarray) -> bool:
    c = points - points.mean(axis=0)
    return bool(np.linalg.matrix_rank(c, tol=1e-9 * max(1.0, float(np.abs(points).max()))) == 3)


def convex_pieces(path: str | os.PathLike, threshold: float = DEFAULT_THRESHOLD,
                  max_pieces: int = -1) -> Decomposition:
    """The mesh of ``path`` and its convex pieces, from the cache beside it when present.

    Raises MeshError (bad file or failed decomposition)."""
    if not (0.0 < float(threshold) <= 1.0):
        raise MeshError(f"threshold: must be in (0, 1], got {threshold!r}")
    vertices, faces = read_mesh(path)
    cache = cache_path(path, threshold, max_pieces, file_digest(path))
    pieces = _read_cache(cache)
    if pieces is None:
        pieces = decompose(vertices, faces, threshold, max_pieces)
        _write_cache(cache, pieces)
    return Decomposition(vertices, faces, tuple(pieces))


def _read_cache(cache: Path) -> list[np.ndarray] | None:
    if not cache.is_file():
        return None
    try:
        with np.load(cache, allow_pickle=False) as z:
            pts = np.asarray(z["points"], float)
            ptr = np.asarray(z["ptr"], np.int64)
        if pts.ndim != 2 or pts.shape[1] != 3 or ptr[0] != 0 or ptr[-1] != pts.shape[0] or np.any(np.diff(ptr) < 4):
            return None
        if not np.all(np.isfinite(pts)):
            return None
        return [pts[a:b] for a, b in zip(ptr[:-1], ptr[1:])]
    except (OSError, ValueError, KeyError):
        return None


def _write_cache(cache: Path, pieces: list[np.ndarray]) -> None:
    ptr = np.concatenate([[0], np.cumsum([q.shape[0] for q in pieces])]).astype(np.int64)
    try:
        fd, tmp = tempfile.mkstemp(prefix=cache.name + ".", suffix=".tmp", dir=cache.parent)
    except OSError:
        return   # read-only folder: no cache
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, points=np.vstack(pieces), ptr=ptr)
        os.replace(tmp, cache)
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass


# ----------------------------------------------------------------------------- building meshes


def _ear_clip(poly: np.ndarray) -> list[tuple[int, int, int]]:
    """Triangles (counter-clockwise) of a simple polygon (K, 2) given counter-clockwise."""
    idx = list(range(len(poly)))
    tris: list[tuple[int, int, int]] = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    guard = 0
    while len(idx) > 3 and guard < 10 * len(poly) ** 2:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = poly[i0], poly[i1], poly[i2]
            if cross(a, b, c) <= 1e-14:
                continue   # reflex or degenerate corner
            if any(cross(a, b, poly[j]) >= 0 and cross(b, c, poly[j]) >= 0 and cross(c, a, poly[j]) >= 0
                   for j in idx if j not in (i0, i1, i2)):
                continue   # another vertex inside the ear
            tris.append((i0, i1, i2))
            del idx[k]
            break
        else:
            raise ValueError("polygon: not simple or not counter-clockwise")
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def extruded_polygon(polygon, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed prism: the simple polygon (K, 2) m in the xy plane (either orientation) swept
    along z over [0, height]. Returns (vertices (2K, 3), faces (4K − 4, 3)), outward-oriented."""
    poly = np.asarray(polygon, float).reshape(-1, 2)
    area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1]))
    if area < 0:
        poly = poly[::-1]
    K = len(poly)
    v = np.vstack([np.c_[poly, np.zeros(K)], np.c_[poly, np.full(K, float(height))]])
    faces = []
    for a, b, c in _ear_clip(poly):
        faces.append((K + a, K + b, K + c))   # top, seen from +z
        faces.append((a, c, b))               # bottom, seen from −z
    for i in range(K):
        j = (i + 1) % K
        faces.append((i, j, K + j))
        faces.append((i, K + j, K + i))
    return v, np.array(faces, np.int64)


def write_stl(path: str | os.PathLike, vertices, faces) -> None:
    """Write a binary STL (through trimesh)."""
    import trimesh
    trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces, np.int64), process=False).export(
        str(path), file_type="stl")
