"""A short tour of the KR16 models (``kr16-models demo``)."""

from __future__ import annotations

import time

import numpy as np

from .identification import base_parameters
from .model import PARAMETER_NAMES
from .robot import KR16
from .simulation import simulate


def main() -> int:
    np.set_printoptions(precision=4, suppress=True, linewidth=100)
    robot = KR16()
    print(robot)
    home = np.radians([0, -90, 90, 0, 0, 0])
    print("\nHome pose (A2 = -90, A3 = +90 deg): tool0 pose\n", robot.fkine(home))
    q = np.radians([20, -60, 100, 30, 45, -20])
    J = robot.jacob0(q)
    print(f"\nAt q = {np.degrees(q).round(1)} deg:")
    print("  tool position (m)         ", robot.fkine(q)[:3, 3])
    print("  manipulability sqrt(det JJ^T)", float(np.sqrt(np.linalg.det(J @ J.T))))
    print("  gravity torques Q (N m)   ", robot.gravload(q))
    print("  M(q) diagonal (kg m^2)    ", np.diag(robot.inertia(q)))
    qd = np.full(6, 0.5)
    print("  rne(q, 0.5 rad/s, 0) (N m)", robot.rne(q, qd, np.zeros(6)))
    payload = robot.with_payload(16.0, [0.0, 0.08, 0.12])  # rated load, data-sheet CoG
    print("  Q with the 16 kg payload  ", payload.gravload(q))

    # The study's simulation: released at rest from the zero pose, zero torques, no friction.
    p = robot.parameters
    p[:, PARAMETER_NAMES.index("Fc_pos"):] = 0.0  # Fc_pos, Fc_neg, Fv
    robot.parameters = p
    t = np.linspace(0.0, 1.0, 1001)
    start = time.perf_counter()
    motion = simulate(robot, np.zeros(6), np.zeros(6), t)
    elapsed = time.perf_counter() - start
    E = robot.energy(motion.q, motion.qd).sum(axis=1)
    print(f"\nReleased from the zero pose, 1 s under gravity (RK4, 1 ms step, {elapsed * 1e3:.0f} ms):")
    print("  final A2, A3 (deg)        ", np.degrees(motion.q[-1, 1:3]))
    print(f"  energy drift              {np.abs(E - E[0]).max():.2e} J "
          f"(potential energy spent {E[0] - robot.energy(motion.q, motion.qd)[-1, 1]:.1f} J)")

    base = base_parameters(robot)
    print(f"\nIdentifiable (base) parameters: {base.rank} of {robot.parameters.size}; the first five:")
    for line in base.describe()[:5]:
        print("  " + line)
    return 0
