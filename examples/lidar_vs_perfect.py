"""Fly built-in scenes on lidar points only (a vehicle's ``lidar``, simulation/lidar.py) against perfect sensing.

    python examples/lidar_vs_perfect.py     # prints the markdown table of docs/meshes.md
"""
from __future__ import annotations

import dataclasses

from gyroavoid.scenarios import load_scenario
from gyroavoid.simulation import simulate
from gyroavoid.simulation.lidar import Lidar


def _row(name, tag, m):
    ttg = "n/a" if m["time_to_goal_s"] is None else f"{m['time_to_goal_s']:.1f}"
    return (f"| {name} | {tag} | {'yes' if m['collided'] else 'no'} | {m['min_clearance_m']:.3f} | "
            f"{m['final_position_error_m']:.2e} | {ttg} | {m['peak_command_rate']:.3g} | "
            f"{m['max_lyapunov_increase']:.3g} |")


def main():
    print("| scene | sensing | collided | min clearance [m] | final error [m] | time to goal [s] | "
          "peak command rate [rad/s²] | max V₂ increase |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("paper-quadrotor", "headon-cylinder", "mesh-arch"):
        sc = load_scenario(name)
        print(_row(name, "perfect", simulate(sc).metrics["vehicles"][0]), flush=True)
        for smooth in (False, True):
            lidar = Lidar(rays_h=180, rays_v=32, fov_v_deg=90.0, range=3.0, noise_std=0.01, seed=1,
                          rate_hz=20.0, smooth=smooth)
            v = dataclasses.replace(sc.vehicles[0], lidar=lidar)
            out = simulate(dataclasses.replace(sc, vehicles=(v,))).metrics["vehicles"][0]
            print(_row(name, "lidar, blended" if smooth else "lidar, replaced", out), flush=True)


if __name__ == "__main__":
    main()
