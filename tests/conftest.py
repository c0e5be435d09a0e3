"""Shared fixtures and the tolerances of the test suite (defined here, once)."""

import platform
import shlex
import shutil
import subprocess
import sysconfig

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
ROBOTS = ["kr16", "kr16_arc_hw", "kr16_mdh", "puma560", "ur5"]


def compiled_robots():
    names = available()
    return [name for name in ROBOTS if name in names] + sorted(set(names) - set(ROBOTS))


def random_rigid(rng, translation=0.3):
    """A random rigid transform (axis-angle rotation, translation within +-``translation`` m),
    so that base and tool poses really enter the checks."""
    return rigid_transform(rng.normal(size=3), rng.uniform(-np.pi, np.pi),
                           rng.uniform(-translation, translation, 3))


def wrap(angle):
    """Angles (rad) to [-pi, pi)."""
    return (angle + np.pi) % (2 * np.pi) - np.pi


@pytest.fixture(params=compiled_robots())
def robot(request):
    return Robot(request.param)


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


# Building the generated C outside setup.py ----------------------------------------------------
#: The compiler Python's extensions are built with, and clang as well where it is installed.
C_COMPILERS = [sysconfig.get_config_var("CC") or "cc"] + (["clang"] if shutil.which("clang") else [])
#: What every C build of the tests asks for: the kernels are C99 and warning-free.
C_FLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fno-math-errno"]


def glibc_with_libmvec() -> bool:
    """What setup.py links libmvec for: x86-64 Linux with glibc >= 2.35."""
    libc, version = platform.libc_ver()
    if platform.system() != "Linux" or platform.machine() != "x86_64" or libc != "glibc":
        return False
    return tuple(int(part) for part in version.split(".")[:2]) >= (2, 35)


def cpu_flags() -> set:
    """The CPU's feature flags (Linux: the first flags line of /proc/cpuinfo; empty where
    there is none)."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


def cpu_has_avx2() -> bool:
    """The CPU has AVX2."""
    return "avx2" in cpu_flags()


def cpu_has_avx512() -> bool:
    """The CPU has the AVX-512 subsets the eight-state batch kernels are compiled for (F, DQ)."""
    return {"avx512f", "avx512dq"} <= cpu_flags()


#: The ways kernel_math.h is built on this machine: plain C, and with libmvec where setup.py
#: links it.
MATH_BUILDS = ["scalar"] + (["libmvec"] if glibc_with_libmvec() else [])


def compile_c(compiler, sources, output, includes=(), libmvec=False, flags=()):
    """Compile and link C sources with :data:`C_FLAGS`, libmvec as setup.py links it; with
    ``output`` None, only check them (-fsyntax-only: every diagnostic that needs no
    optimisation)."""
    command = [*shlex.split(compiler), *C_FLAGS, *flags]
    command += [f"-I{folder}" for folder in includes]
    command += ["-DKERNEL_MATH_LIBMVEC=1"] if libmvec else []
    command += [str(source) for source in sources]
    if output is None:
        command += ["-fsyntax-only"]
    else:
        command += ["-o", str(output)] + (["-lmvec"] if libmvec else []) + ["-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(command)}\n{result.stderr}"
