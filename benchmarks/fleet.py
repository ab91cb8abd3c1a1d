"""Fleet scaling: closed-loop steps per second for 7 … 200 vehicles at a fixed density.

Each fleet starts in a random box (one vehicle per 27 m³, i.e. 3 m apart on average) and
flies to a grid of 3 m spacing, so paths cross; every vehicle runs the §VI-A satellite
controller (detection range 2 m) and treats the others as moving obstacles. Two shapes:

- ``hexagon``: the mirror segment (hexagonal prism, circumradius 0.3 m): vehicle pairs have
  no closed form; the compiled GJK/EPA measures them (geometry/gjk.py; before issue 16, coal
  measured every broad-phase candidate from Python);
- ``sphere`` (radius 0.3 m): every pair has a closed form.

Both are one compiled call per run.

``grid`` is the simulator (uniform-grid broad phase); ``every pair`` measures all N(N−1)/2
pairs each period, as the loop did before it had a broad phase (same trajectories: pairs
beyond the detection range are invisible to the controller). Figures are the best of a
few repetitions after a warm-up run, on one core.
"""
from __future__ import annotations

import time

from gyroavoid.scenarios import loads_scenario
from gyroavoid.simulation import simulate
from gyroavoid.simulation.broadphase import BROAD_GRID, BROAD_NONE

SIZES = (7, 50, 100, 200)
SPACING = 3.0     # m: one vehicle per SPACING³ of the start box, goal grid spacing
SHAPES = {
    "hexagon": '{ type = "hexagonal_prism", circumradius = 0.3, thickness = 0.1 }',
    "sphere": '{ type = "sphere", radius = 0.3 }',
}


def fleet_scenario(n: int, shape: str, duration: float = 5.0, seed: int = 1):
    side = SPACING * n ** (1.0 / 3.0)
    return loads_scenario(f"""
        name = "bench-fleet-{n}"
        duration = {duration}
        dt = 0.01
        [fleet]
        count = {n}
        model = "satellite"
        seed = {seed}
        shape = {SHAPES[shape]}
        start = {{ kind = "random_box", size = [{side}, {side}, {side}], min_gap = 0.3 }}
        formation = {{ kind = "grid", spacing = {SPACING} }}
    """)


def measure(n: int, shape: str, broad: int = BROAD_GRID, repeat: int = 3, duration: float = 5.0) -> dict:
    s = fleet_scenario(n, shape, duration)
    simulate(s, broad_phase=broad)          # warm-up: compile or load the caches
    best, res = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate(s, broad_phase=broad)
        best = min(best, time.perf_counter() - t0)
    steps = s.n_steps
    prox = res.metrics["proximity"]
    queries = int(prox.split("(")[1].split()[0]) if "coal" in prox else 0
    return {"n": n, "shape": shape, "broad": "grid" if broad == BROAD_GRID else "every pair",
            "steps_per_s": steps / best, "us_per_vehicle_step": best / (steps * n) * 1e6,
            "coal_per_step": queries / (steps + 1), "kernel_calls": res.metrics["fleet"]["kernel_calls"],
            "collided": res.metrics["fleet"]["collided_count"]}


def table() -> list[dict]:
    rows = []
    for shape in SHAPES:
        for n in SIZES:
            rows.append(measure(n, shape))
    rows.append(measure(200, "hexagon", BROAD_NONE, repeat=1, duration=0.5))
    rows.append(measure(200, "sphere", BROAD_NONE, repeat=1, duration=1.0))
    return rows


def run() -> list[tuple[str, float, str, str]]:
    """(what, measured, unit, target) rows for ``python -m benchmarks``, and the table."""
    out = []
    for r in table():
        what = f"fleet of {r['n']:>3} {r['shape']}s, {r['broad']}: steps/s"
        out.append((what, r["steps_per_s"], "steps/s",
                    f"- ({r['us_per_vehicle_step']:.2f} us per vehicle-step, {r['coal_per_step']:.0f} coal queries/step)"))
    return out


if __name__ == "__main__":
    print(f"{'vehicles':>8}  {'shape':<8} {'broad phase':<11} {'steps/s':>9} {'us/vehicle-step':>16} "
          f"{'coal/step':>10} {'kernel calls':>12}")
    for r in table():
        print(f"{r['n']:>8}  {r['shape']:<8} {r['broad']:<11} {r['steps_per_s']:>9,.0f} {r['us_per_vehicle_step']:>16.2f} "
              f"{r['coal_per_step']:>10.0f} {r['kernel_calls']:>12}")
