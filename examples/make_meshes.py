"""Write the built-in mesh files (scenarios/builtin/meshes/): a U-shaped trap and an arch.

Run from the repository root: ``python examples/make_meshes.py``. Both are closed prisms
(geometry/mesh.py, extruded_polygon) in their own frame, metres.
"""
from pathlib import Path

import numpy as np

from gyroavoid.geometry.mesh import extruded_polygon, write_stl

OUT = Path(__file__).resolve().parents[1] / "src/gyroavoid/scenarios/builtin/meshes"


def u_trap():
    """A U opening towards −x: inner 1.2 m deep and 1.6 m wide, walls 0.2 m thick, 3 m tall."""
    t, w, d = 0.2, 0.8, 1.2   # wall thickness, inner half width, inner depth
    poly = [(-d, w), (0.0, w), (0.0, -w), (-d, -w), (-d, -w - t), (t, -w - t), (t, w + t), (-d, w + t)]
    return extruded_polygon(poly, 3.0)


def arch():
    """A gate in the y-z plane, 0.4 m deep along x: posts 0.4 m wide, opening 1.4 m wide,
    straight sides to 1.2 m and a half-circle top (apex 1.9 m), outer block 2.2 x 2.4 m."""
    half_out, half_in, z_spring, top = 1.1, 0.7, 1.2, 2.4
    ang = np.linspace(0.0, np.pi, 17)
    inner = [(half_in * np.cos(a), z_spring + half_in * np.sin(a)) for a in ang]   # right → left over the top
    poly = [(half_out, 0.0), (half_out, top), (-half_out, top), (-half_out, 0.0), (-half_in, 0.0)]
    poly += inner[::-1] + [(half_in, 0.0)]
    v2, f = extruded_polygon(poly, 0.4)      # polygon in (y, z), swept along the third axis
    v = np.c_[v2[:, 2] - 0.2, v2[:, 0], v2[:, 1]]   # (y, z, s) → x = s − 0.2, y, z
    return v, f   # a cyclic permutation of the axes: orientation kept


if __name__ == "__main__":
    OUT.mkdir(parents=True, exist_ok=True)
    for name, (v, f) in {"u-trap.stl": u_trap(), "arch.stl": arch()}.items():
        write_stl(OUT / name, v, f)
        print(OUT / name, len(v), "vertices", len(f), "triangles")
