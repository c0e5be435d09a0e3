"""Shared fixtures and the tolerances of the test suite (defined here, once)."""

import numpy as np
import pytest

from kr16_models import Robot, available
from kr16_models.verify import rigid_transform

#: Compiled kernels against the numpy reference (absolute, SI units).
KERNEL_ATOL = 1e-12
#: Central finite differences (step FD_STEP): truncation error O(h^2) ~ 1e-10 for these arms.
FD_STEP = 1e-6
FD_ATOL = 1e-7
#: Random states drawn per robot for the kernel-versus-reference checks.
STATES = 2000

#: Every robot shipped and compiled; the KR16 first.
ROBOTS = ["kr16", "kr16_arc_hw", "kr16_mdh", "puma560"]


def compiled_robots():
    names = available()
    return [name for name in ROBOTS if name in names] + sorted(set(names) - set(ROBOTS))


def random_rigid(rng, translation=0.3):
    """A random rigid transform (axis-angle rotation, translation within +-``translation`` m),
    so that base and tool poses really enter the checks."""
    return rigid_transform(rng.normal(size=3), rng.uniform(-np.pi, np.pi),
                           rng.uniform(-translation, translation, 3))


@pytest.fixture(params=compiled_robots())
def robot(request):
    return Robot(request.param)


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)
