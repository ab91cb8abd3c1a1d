"""Control laws: the gyroscopic term (eqs. 7–8), Algorithm 1 (§IV) and Algorithm 2 (§V).

Each law is one numba kernel, shared by the single-run and batch simulators and by the
standalone controllers of :mod:`gyroavoid.control.standalone`.
"""
from .activation import ACTIVATION_ON_OFF, ACTIVATION_SMOOTH, ACTIVATION_TANGENT, activation_weight, smoothstep5
from .attitude import attitude_torque
from .config import ControllerConfig
from .fully_actuated import algorithm1, desired_force
from .gyroscopic import (
                         D_MIN,
                         VD_BRAKE,
                         VD_PROJECT,
                         admissible_desired_velocity,
                         gyroscopic_force,
                         gyroscopic_term,
                         total_gyroscopic_force,
)

__all__ = [
    "ACTIVATION_ON_OFF", "ACTIVATION_SMOOTH", "ACTIVATION_TANGENT", "activation_weight", "smoothstep5", "ControllerConfig",
    "D_MIN", "VD_BRAKE", "VD_PROJECT", "admissible_desired_velocity", "gyroscopic_force", "gyroscopic_term",
    "total_gyroscopic_force", "attitude_torque", "algorithm1", "desired_force",
]
