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

from gyroavoid.scenarios import load_scenario
from gyroavoid.scenarios.mesh_traps import exact_arch, exact_u
from gyroavoid.simulation import simulate

STARTS_Y = (-0.3, -0.1, 0.1, 0.3, 0.5)


def u_scene(height_scale):
    """mesh-u-trap with the mesh scaled by ``height_scale`` along z (the file's walls: 3 m)."""
    from gyroavoid.scenarios.loader import loads_scenario
    from gyroavoid.scenarios.registry import scenario_source, source_dir
    text, src = scenario_source("mesh-u-trap")
    text = text.replace("scale = [1.0, 1.0, 0.5]", f"scale = [1.0, 1.0, {height_scale}]").replace(
        "duration = 60.0", "duration = 90.0")
    return loads_scenario(text, base_dir=source_dir(src))


def row(tag, results):
    ok = sum(r["time_to_goal_s"] is not None for r in results)
    coll = sum(bool(r["collided"]) for r in results)
    clear = min(r["min_clearance_m"] for r in results)
    return f"| {tag} | {len(results)} | {ok}/{len(results)} | {coll} | {clear:.3f} |"


def main(argv=()):
    lines = ["| scene | obstacles | runs | reached the goal | collisions | min clearance [m] |",
             "|---|---|---|---|---|---|"]
    for name, exact, scene in (("mesh-u-trap (walls 1.5 m)", lambda: exact_u(1.0, 1.0, 1.5),
                                lambda: load_scenario("mesh-u-trap")),
                               ("mesh-u-trap, walls 3 m", lambda: exact_u(1.0, 1.0, 3.0), lambda: u_scene(1.0)),
                               ("mesh-u-trap, walls 9 m", lambda: exact_u(1.0, 1.0, 9.0), lambda: u_scene(3.0)),
                               ("mesh-arch", lambda: exact_arch(1.5), lambda: load_scenario("mesh-arch"))):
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
