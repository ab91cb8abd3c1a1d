"""Mesh scenes against the same scenes known exactly as convex pieces (issue 18).

For the built-in ``mesh-u-trap`` and ``mesh-arch`` scenes, fly the quadrotor from several starts
(y offsets) twice: once with the mesh's CoACD pieces (what a user with an STL file gets), once
with an exact convex decomposition of the same solid written by hand (the U: three boxes; the
arch: two posts and one trapezoid prism per facet of the round top). Prints a markdown table:
success (goal reached within tolerance), collisions, smallest clearance.

    python examples/mesh_vs_convex.py            # about a minute once the kernels are compiled
"""
from __future__ import annotations

import dataclasses
import sys

import numpy as np

from gyroavoid.geometry import Box, ConvexHull
from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import ObstacleSpec, simulate

STARTS_Y = (-0.3, -0.1, 0.1, 0.3, 0.5)


def exact_u(h=3.0):
    """The U of examples/make_meshes.py as three boxes (z from 0 to h m; the file: 3 m)."""
    return [ObstacleSpec(Box((0.2, 2.0, h)), [0.1, 0.0, 0.5 * h], name="u bottom"),
            ObstacleSpec(Box((1.2, 0.2, h)), [-0.6, 0.9, 0.5 * h], name="u side +y"),
            ObstacleSpec(Box((1.2, 0.2, h)), [-0.6, -0.9, 0.5 * h], name="u side -y")]


def u_scene(height_scale):
    """mesh-u-trap with the mesh scaled by ``height_scale`` along z (the file's walls: 3 m)."""
    from gyroavoid.scenarios.loader import loads_scenario
    from gyroavoid.scenarios.registry import scenario_source, source_dir
    text, src = scenario_source("mesh-u-trap")
    text = text.replace("scale = [1.0, 1.0, 0.5]", f"scale = [1.0, 1.0, {height_scale}]").replace(
        "duration = 60.0", "duration = 90.0")
    return loads_scenario(text, base_dir=source_dir(src))


def exact_arch(s=1.5):
    """The arch of examples/make_meshes.py at scale s (mesh-arch: 1.5): posts |y| in [0.7, 1.1] s,
    and above the 16-facet arc (radius 0.7 s, spring line 1.2 s) one prism per facet up to the
    top (2.4 s); 0.4 s deep."""
    out = [ObstacleSpec(Box((0.4 * s, 0.4 * s, 2.4 * s)), [0.0, k * 0.9 * s, 1.2 * s], name=f"post {k:+d}")
           for k in (-1, 1)]
    ang = np.linspace(0.0, np.pi, 17)
    arc = s * np.c_[0.7 * np.cos(ang), 1.2 + 0.7 * np.sin(ang)]
    for k in range(16):
        (y0, z0), (y1, z1) = arc[k], arc[k + 1]
        quad = [(y0, z0), (y1, z1), (y1, 2.4 * s), (y0, 2.4 * s)]
        pts = np.array([(x, y, z) for x in (-0.2 * s, 0.2 * s) for y, z in quad])
        c = pts.mean(axis=0)
        out.append(ObstacleSpec(ConvexHull(pts - c), c, name=f"top {k}"))
    return out


def row(tag, results):
    ok = sum(r["time_to_goal_s"] is not None for r in results)
    coll = sum(bool(r["collided"]) for r in results)
    clear = min(r["min_clearance_m"] for r in results)
    return f"| {tag} | {len(results)} | {ok}/{len(results)} | {coll} | {clear:.3f} |"


def main(argv=()):
    lines = ["| scene | obstacles | runs | reached the goal | collisions | min clearance [m] |",
             "|---|---|---|---|---|---|"]
    for name, exact, scene in (("mesh-u-trap (walls 1.5 m)", lambda: exact_u(1.5), lambda: load_scenario("mesh-u-trap")),
                               ("mesh-u-trap, walls 3 m", lambda: exact_u(3.0), lambda: u_scene(1.0)),
                               ("mesh-u-trap, walls 9 m", lambda: exact_u(9.0), lambda: u_scene(3.0)),
                               ("mesh-arch", exact_arch, lambda: load_scenario("mesh-arch"))):
        base = scene()
        ground = [o for o in base.obstacles if not o.group]
        pieces = [o for o in base.obstacles if o.group]
        for label, obstacles in ((f"mesh, {len(pieces)} CoACD pieces", pieces),
                                 (f"exact convex, {len(exact())} pieces", exact())):
            results = []
            for y in STARTS_Y:
                v = base.vehicles[0]
                v = dataclasses.replace(v, position=np.array([v.position[0], y, v.position[2]]))
                sc = dataclasses.replace(base, vehicles=(v,), obstacles=tuple(obstacles + ground))
                results.append(simulate(sc).metrics["vehicles"][0])
            lines.append(row(f"{name} | {label}", results))
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1:])
