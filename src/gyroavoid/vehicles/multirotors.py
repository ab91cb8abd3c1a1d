"""Multirotor presets and RotorPy parameter dicts (docs/multirotors.md).

A multirotor is data: :class:`~gyroavoid.vehicles.quadrotor.QuadrotorParams` with its rotor
positions, spin directions, thrust and drag-moment coefficients, speed limits and motor time
constant. Any layout whose mixing matrix has rank 4 (thrust and three torques) flies: "+",
"x", hexarotors, octorotors, non-planar ones. The presets:

- ``"paper"``: the paper's vehicle of §VI-B (eq. 15's "+" layout, instant motors; the default);
- ``"crazyflie"``: RotorPy's ``crazyflie_params`` (30 g, "x" layout at 43 mm, k_t = 2.3e-8,
  k_m = 7.8e-10, 0–2,500 rad/s, τ_m = 72 ms; rotor radius 23 mm, the 45 mm propellers);
- ``"hexarotor"``: a 1.2 kg "x"-type hexarotor (arm 0.25 m, the Hummingbird's rotors,
  0–1,500 rad/s, τ_m = 30 ms; this project's choice of a plausible vehicle);
- ``"quad-2kg"``: a 2 kg "x" quadrotor (arm 0.25 m, k_t = 1e-5, k_m = 1.6e-7, 0–1,200 rad/s,
  τ_m = 50 ms; this project's choice).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .quadrotor import PRESETS, QuadrotorParams

__all__ = ["PRESETS", "preset", "x_layout", "ring_layout", "from_rotorpy"]


def ring_layout(n: int, radius: float, phase_deg: float = 0.0, z: float = 0.0):
    """n rotors evenly on a circle of ``radius`` m, the first at ``phase_deg`` from body x,
    counter-clockwise; spin signs alternating +1, −1, ... Returns (positions, directions)."""
    pos = tuple((radius * math.cos(math.radians(phase_deg + 360.0 * j / n)),
                 radius * math.sin(math.radians(phase_deg + 360.0 * j / n)), z) for j in range(n))
    return pos, tuple(1.0 if j % 2 == 0 else -1.0 for j in range(n))


def x_layout(arm: float):
    """RotorPy's "x" quadrotor: rotors at arm·(±1, ±1)/√2 in the order (+,+), (+,−), (−,−), (−,+),
    spin signs (+1, −1, +1, −1) (crazyflie_params, hummingbird_params)."""
    a = arm / math.sqrt(2.0)
    return ((a, a, 0.0), (a, -a, 0.0), (-a, -a, 0.0), (-a, a, 0.0)), (1.0, -1.0, 1.0, -1.0)


def _crazyflie() -> QuadrotorParams:
    pos, dirs = x_layout(0.043)
    return QuadrotorParams(mass=0.03, inertia=(1.43e-5, 1.43e-5, 2.89e-5), arm=0.043, rotor_radius=0.0225,
                           k_t=2.3e-8, k_m=7.8e-10, rotor_speed_min=0.0, rotor_speed_max=2500.0,
                           rotor_positions=pos, rotor_directions=dirs, motor_time_constant=0.072,
                           thrust_floor=0.003)


def _hexarotor() -> QuadrotorParams:
    pos, dirs = ring_layout(6, 0.25, 30.0)
    return QuadrotorParams(mass=1.2, inertia=(1.6e-2, 1.6e-2, 3.0e-2), arm=0.25, rotor_radius=0.10,
                           k_t=5.57e-6, k_m=1.36e-7, rotor_speed_min=0.0, rotor_speed_max=1500.0,
                           rotor_positions=pos, rotor_directions=dirs, motor_time_constant=0.03,
                           thrust_floor=0.12)


def _quad2kg() -> QuadrotorParams:
    pos, dirs = x_layout(0.25)
    return QuadrotorParams(mass=2.0, inertia=(3.0e-2, 3.0e-2, 5.5e-2), arm=0.25, rotor_radius=0.13,
                           k_t=1.0e-5, k_m=1.6e-7, rotor_speed_min=0.0, rotor_speed_max=1200.0,
                           rotor_positions=pos, rotor_directions=dirs, motor_time_constant=0.05,
                           thrust_floor=0.2)


#: name → factory of the preset's parameters (scenario files: ``params.preset = "crazyflie"``):
#: the registry of vehicles/quadrotor.py (QuadrotorParams.presets()), filled here
PRESETS.update({"paper": QuadrotorParams, "crazyflie": _crazyflie, "hexarotor": _hexarotor, "quad-2kg": _quad2kg})


def preset(name: str, **overrides) -> QuadrotorParams:
    """The preset ``name`` (a key of :data:`PRESETS`) with ``overrides`` (field = value) applied."""
    if name not in PRESETS:
        raise ValueError(f"params.preset: unknown preset {name!r}; known presets: {', '.join(PRESETS)}")
    base = PRESETS[name]()
    if overrides:
        import dataclasses
        base = dataclasses.replace(base, **overrides)
    return base.validated()


def from_rotorpy(params: Mapping[str, Any], rotor_radius: float | None = None, aero: bool = False,
                 **overrides) -> QuadrotorParams:
    """QuadrotorParams from a RotorPy parameter dict (e.g. ``rotorpy.vehicles.crazyflie_params.quad_params``).

    Reads mass, Ixx/Iyy/Izz (the products of inertia must be 0: gyroavoid's J is diagonal),
    rotor_pos (r1 … rN, body frame, m), rotor_directions, k_eta (thrust, N/(rad/s)²), k_m
    (drag moment, N m/(rad/s)²), tau_m (s), rotor_speed_min/max (rad/s); ``rotor_radius`` (m)
    from the dict if present, else the argument, else 0.5 × the arm. ``aero``: also read the
    aerodynamic coefficients c_Dx/c_Dy/c_Dz, k_d, k_z, k_h, k_flap (what RotorPy's
    ``Multirotor(..., aero=True)`` simulates; gyroavoid's simulator then models them,
    dynamics/aero.py; the controller never uses them). ValueError naming the key on a
    missing or bad entry.
    """
    def get(key):
        if key not in params:
            raise ValueError(f"rotorpy params: missing {key!r}")
        return params[key]

    for k in ("Ixy", "Iyz", "Ixz"):
        if float(params.get(k, 0.0)) != 0.0:
            raise ValueError(f"rotorpy params: {k} = {params[k]!r}; only a diagonal inertia is supported")
    rp = get("rotor_pos")
    if not isinstance(rp, Mapping) or not rp:
        raise ValueError("rotorpy params: 'rotor_pos' must be a dict r1 … rN of 3-vectors")
    pos = tuple(tuple(float(c) for c in np.asarray(rp[k], float).reshape(3)) for k in rp)
    dirs = tuple(float(d) for d in np.asarray(get("rotor_directions"), float).reshape(-1))
    n = int(params.get("num_rotors", len(pos)))
    if n != len(pos):
        raise ValueError(f"rotorpy params: num_rotors = {n} but rotor_pos has {len(pos)} entries")
    arm = float(np.mean([math.hypot(p[0], p[1]) for p in pos]))
    rr = params.get("rotor_radius", rotor_radius if rotor_radius is not None else 0.5 * arm)
    kw: dict[str, Any] = dict(
        mass=float(get("mass")), inertia=(float(get("Ixx")), float(get("Iyy")), float(get("Izz"))), arm=arm,
        rotor_radius=float(rr), k_t=float(get("k_eta")), k_m=float(get("k_m")),
        rotor_speed_min=float(get("rotor_speed_min")), rotor_speed_max=float(get("rotor_speed_max")),
        rotor_positions=pos, rotor_directions=dirs, motor_time_constant=float(params.get("tau_m", 0.0)),
        thrust_floor=0.01 * float(get("mass")) * 9.81)
    if aero:
        kw.update(drag_coefficients=(float(params.get("c_Dx", 0.0)), float(params.get("c_Dy", 0.0)),
                                     float(params.get("c_Dz", 0.0))),
                  rotor_drag=float(params.get("k_d", 0.0)), induced_inflow=float(params.get("k_z", 0.0)),
                  translational_lift=float(params.get("k_h", 0.0)), flapping=float(params.get("k_flap", 0.0)))
    kw.update(overrides)
    return QuadrotorParams(**kw).validated()
