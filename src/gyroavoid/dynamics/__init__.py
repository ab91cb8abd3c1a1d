"""Dynamics: the rigid body of eqs. (1)–(3), external force models, and a Lie-group integrator."""
from .external import ENV_NONE, ENV_GRAVITY, ENV_ORBIT, external_force, cw_closed_form
from .rigid_body import rigid_body_rates, kinetic_energy, angular_momentum_world
from .integrator import rkmk4_step

__all__ = [
    "ENV_NONE", "ENV_GRAVITY", "ENV_ORBIT", "external_force", "cw_closed_form",
    "rigid_body_rates", "kinetic_energy", "angular_momentum_world", "rkmk4_step",
]
