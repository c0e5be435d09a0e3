"""The KUKA KR 16-2 in ten minutes: poses, Jacobian, inverse kinematics and dynamics.

Run from anywhere once the package is built (``./quickstart test`` or ``pip install -e .``):

    python examples/kr16_tour.py

Every call takes one state (shape (6,)) or a batch (shape (N, 6)); joint values are KUKA axis
values A1..A6 in radians, as the controller shows them (in degrees).
"""

import numpy as np

from kr16_models import KR16


def main() -> None:
    robot = KR16()
    print(robot)
    np.set_printoptions(precision=4, suppress=True)

    # Forward kinematics at the home pose A2 = -90 deg, A3 = +90 deg (arm up, forearm forward).
    home = np.radians([0, -90, 90, 0, 0, 0])
    T = robot.fkine(home)
    print("tool pose at home (m):\n", T)

    # The geometric Jacobian: rows [v; w] (linear velocity first), columns A1..A6. Home has
    # A5 = 0, a wrist singularity (axes 4 and 6 aligned): rank 5.
    J = robot.jacob0(home)
    print("J0 at home, shape", J.shape, "rank", np.linalg.matrix_rank(J))

    # Inverse kinematics: the valid solution nearest a reference, and all eight branches.
    q = np.radians([20, -70, 100, 30, 60, -40])
    solution = robot.ikine(robot.fkine(q), q_ref=q)
    print("ikine recovers q:", solution.success, np.allclose(solution.q, q, atol=1e-9))
    branches = robot.ikine_all(robot.fkine(q))
    print("valid branches:", int(np.count_nonzero(branches.valid)), "of", len(branches.valid))

    # Dynamics: tau = M qdd + C qd + Q + friction_torque (joint torques in N m).
    qd = np.radians([30, -20, 40, 60, -50, 90])
    qdd = np.radians([100, 50, -80, 200, 100, -150])
    tau = robot.rne(q, qd, qdd)
    check = robot.inertia(q) @ qdd + robot.coriolis(q, qd) @ qd + robot.gravload(q) \
        + robot.friction_torque(qd)
    print("rne (N m):", tau)
    print("rne == M qdd + C qd + Q + F:", np.allclose(tau, check, atol=1e-9))

    # A batch: 10 000 random states within the limits in one call each.
    rng = np.random.default_rng(0)
    states = robot.random_q(10_000, rng)
    poses = robot.fkine(states)
    print("batch of poses:", poses.shape, "highest tool point z = %.3f m" % poses[:, 2, 3].max())

    # A 16 kg payload 0.12 m beyond the flange: a new Robot, no regeneration.
    loaded = robot.with_payload(16.0, [0.0, 0.0, 0.12])
    print("A2 gravity torque at q, unloaded -> loaded: %.1f -> %.1f N m"
          % (robot.gravload(q)[1], loaded.gravload(q)[1]))


if __name__ == "__main__":
    main()
