"""Numeric reference of the kinematics and dynamics, written from the textbook in plain numpy.

It never calls or shares code with the generator or the generated kernels: it is what they are
checked against, and it is itself cross-checked against Pinocchio (``tests/test_reference.py``).
"""

from .dynamics import (accel, coriolis_matrix, coriolis_qd, friction_torque, friction_torques,
                       gravload, inertia, kinetic_energy, potential_energy, rne)
from .kinematics import (dh_transform, fkine, jacob0, jacob_analytic, jacobe, jdot_qd,
                         link_frames, rpy_from_rotation, rpy_rate_matrix)

__all__ = [
    "accel", "coriolis_matrix", "coriolis_qd", "dh_transform", "fkine", "friction_torque",
    "friction_torques", "gravload", "inertia", "jacob0", "jacob_analytic", "jacobe", "jdot_qd",
    "kinetic_energy", "link_frames", "potential_energy", "rne", "rpy_from_rotation",
    "rpy_rate_matrix",
]
