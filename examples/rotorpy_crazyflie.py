"""Fly RotorPy's Crazyflie past a 0.5 × 0.5 × 3 m block with gyroavoid, in RotorPy's own loop.

    pip install "gyroavoid[rotorpy]"
    python examples/rotorpy_crazyflie.py [--aero] [--no-compensation] [--t-final 30] [--k-g-scale S] [--distance-band B]

RotorPy's ``Multirotor(crazyflie_params)`` (its 72 ms motors; aerodynamics with ``--aero``)
is simulated by RotorPy's ``Environment`` at 100 Hz; gyroavoid's
:class:`~gyroavoid.integrations.rotorpy.GyroavoidController` (the Crazyflie's default gains,
derived from its parameters) steers it from (−3, 0.05, 1) to the goal (3, 0, 1) around the
block at the origin. Prints collision, distance to the goal, smallest clearance, the largest
altitude loss and the rotor command range. The default gains are the gentle turn (k_g = 2.5 m,
distance_band 0.8, since version 0.3); ``--k-g-scale 4 --distance-band 0.5`` flies the previous
default (k_g = 10 m), the hard turn of README's time-to-goal study.
"""
from __future__ import annotations

import argparse
import copy

import numpy as np


def fly(t_final: float = 30.0, aero: bool = False, start=(-3.0, 0.05, 1.0), goal=(3.0, 0.0, 1.0),
        sim_rate: int = 100, motor_compensation: bool = True, k_g_scale: float = 1.0,
        distance_band: float | None = None) -> dict:
    """Run the flight; returns a dict of the measured numbers and RotorPy's result.
    ``motor_compensation=False``: the controller ignores the 72 ms motor lag (for comparison);
    ``k_g_scale`` multiplies the default gyroscopic gain; ``distance_band`` replaces the default."""
    from rotorpy.environments import Environment
    from rotorpy.trajectories.hover_traj import HoverTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.world import World

    from gyroavoid.integrations.rotorpy import GyroavoidController

    world = World({"bounds": {"extents": [-5.0, 5.0, -5.0, 5.0, 0.0, 4.0]},
                   "blocks": [{"extents": [-0.25, 0.25, -0.25, 0.25, 0.0, 3.0], "color": [1, 0, 0]}]})
    params = copy.deepcopy(quad_params)
    from gyroavoid.vehicles import from_rotorpy
    gains = from_rotorpy(params).default_controller()
    gains = gains.with_overrides(motor_compensation=motor_compensation, k_g=k_g_scale * gains.k_g,
                                 distance_band=gains.distance_band if distance_band is None else distance_band)
    ctrl = GyroavoidController(params, goal=goal, world=world, dt=1.0 / sim_rate, controller=gains, ground=0.0)
    hover = ctrl.params.hover_rotor_speed
    x0 = {"x": np.array(start, float), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(4, hover)}
    vehicle = Multirotor(params, initial_state=x0, control_abstraction="cmd_motor_speeds", aero=aero)
    env = Environment(vehicle=vehicle, controller=ctrl, trajectory=HoverTraj(x0=np.array(goal, float)),
                      world=world, sim_rate=sim_rate, safety_margin=float(ctrl.shape.bounding_radius))
    res = env.run(t_final=t_final, terminate=False, plot=False, animate_bool=False, verbose=False)
    x = res["state"]["x"]
    cmd = res["control"]["cmd_motor_speeds"]
    clear = min(float(np.min(ctrl.distances(p, np.eye(3))[0])) for p in x[::5])
    return {"exit": res["exit"].value, "collided": res["exit"].name == "COLLISION",
            "goal_distance_m": float(np.linalg.norm(x[-1] - np.asarray(goal))),
            "min_clearance_m": clear, "altitude_loss_m": float(start[2] - np.min(x[:, 2])),
            "rotor_cmd_min": float(np.min(cmd)), "rotor_cmd_max": float(np.max(cmd)),
            "result": res}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aero", action="store_true", help="RotorPy's aerodynamics on (rotor drag, induced inflow)")
    ap.add_argument("--no-compensation", action="store_true", help="controller ignores the motor lag")
    ap.add_argument("--t-final", type=float, default=30.0, help="flight time, s")
    ap.add_argument("--k-g-scale", type=float, default=1.0, help="multiply the default gyroscopic gain k_g")
    ap.add_argument("--distance-band", type=float, default=None, help="the activation's distance band (default: the gains' own, 0.8)")
    a = ap.parse_args()
    out = fly(a.t_final, a.aero, motor_compensation=not a.no_compensation, k_g_scale=a.k_g_scale,
              distance_band=a.distance_band)
    for k, v in out.items():
        if k != "result":
            print(f"{k}: {v}")


if __name__ == "__main__":
    main()
