"""Dynamics: the rigid body of eqs. (1)–(3), external force models, and a Lie-group integrator."""
from .external import ENV_GRAVITY, ENV_NONE, ENV_ORBIT, cw_closed_form, external_force
from .integrator import rkmk4_step
from .rigid_body import angular_momentum_world, kinetic_energy, rigid_body_rates

__all__ = [
    "ENV_NONE", "ENV_GRAVITY", "ENV_ORBIT", "external_force", "cw_closed_form",
    "rigid_body_rates", "kinetic_energy", "angular_momentum_world", "rkmk4_step",
]
