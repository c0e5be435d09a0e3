"""The generated C on its own, as a controller would build it: every robot's kernels compile as
warning-free C99 without Python, and examples/c/kr16_ikine.c, built from generated/kr16 alone,
computes what the Python API computes."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import C_COMPILERS, MATH_BUILDS, compile_c, compiled_robots, wrap
from kr16_models import Robot
from kr16_models.ikine import UNREACHABLE

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated"
EXAMPLE = ROOT / "examples" / "c" / "kr16_ikine.c"
#: Poses run through the example program.
POSES = 20

BUILDS = [(build, compiler) for compiler in C_COMPILERS for build in MATH_BUILDS]


@pytest.mark.parametrize("robot_name", compiled_robots())
@pytest.mark.parametrize("build, compiler", BUILDS)
def test_generated_c_compiles_on_its_own(robot_name, build, compiler):
    """Every kernel of the folder, with only its own headers (no Python, no numpy), checked
    by the compiler (the extensions and the example program build them optimised)."""
    folder = GENERATED / robot_name
    sources = sorted(folder.glob("*.c"))
    assert len(sources) > 10
    compile_c(compiler, sources, None, [folder], build == "libmvec")


@pytest.fixture(scope="module", params=BUILDS, ids=str)
def example(request, tmp_path_factory):
    build, compiler = request.param
    program = tmp_path_factory.mktemp("example") / "kr16_ikine"
    folder = GENERATED / "kr16"
    compile_c(compiler, [EXAMPLE, folder / "fkine_nominal.c", folder / "ikine_nominal.c"],
              program, [folder], build == "libmvec")
    return program


def _run(program, q, displacement=()):
    arguments = [repr(float(x)) for x in (*q, *displacement)]
    result = subprocess.run([str(program), *arguments], capture_output=True, text=True,
                            check=True)
    rows = [[float(x) for x in line.split()] for line in result.stdout.splitlines()]
    T = np.array(rows[:4])
    branches = np.array(rows[4:])
    return T, branches[:, 1] != 0, branches[:, 2].astype(int), branches[:, 3:]


def test_example_program_matches_the_python_api(example):
    robot = Robot("kr16")
    kernels = robot._kernels
    rng = np.random.default_rng(4)
    for q in robot.random_q(POSES, rng):
        T, valid, status, solutions = _run(example, q)
        np.testing.assert_allclose(T, robot.fkine(q), rtol=0, atol=1e-15)
        expected, expected_valid, expected_status = kernels.ikine_nominal(T.ravel(), q)
        assert np.array_equal(valid, expected_valid != 0)
        assert np.array_equal(status, expected_status.astype(int))
        np.testing.assert_allclose(solutions[valid], expected[valid], rtol=0, atol=1e-12)
        # The axis values given are among the solutions (up to 2 pi), and each solves T.
        error = np.abs(wrap(solutions[valid] - q)).max(axis=1)
        assert error.min() < 1e-9
        np.testing.assert_allclose(robot.fkine(solutions[valid]), np.broadcast_to(T, (
            valid.sum(), 4, 4)), rtol=0, atol=1e-10)


def test_example_program_branches_without_a_solution_are_nan(example):
    """Poses moved outwards by up to a metre: some branches (the overhead ones first) lose
    their solution. Those print valid 0, Status -1 and NaN, and are exactly the branches the
    Python API reports as UNREACHABLE; the others still solve the moved pose."""
    robot = Robot("kr16")
    rng = np.random.default_rng(5)
    mixed = 0
    for q in robot.random_q(POSES, rng):
        displacement = rng.uniform(-1.0, 1.0, 3)
        T, valid, status, solutions = _run(example, q, displacement)
        expected = robot.fkine(q)
        expected[:3, 3] += displacement
        np.testing.assert_allclose(T, expected, rtol=0, atol=1e-15)
        assert np.all(np.isnan(solutions[~valid])) and np.all(status[~valid] == -1)
        assert np.all(np.isfinite(solutions[valid])) and np.all(status[valid] >= 0)
        reason = robot.ikine_all(T, q).reason
        np.testing.assert_array_equal(~valid, reason == UNREACHABLE)
        if valid.any():
            np.testing.assert_allclose(robot.fkine(solutions[valid]), np.broadcast_to(T, (
                valid.sum(), 4, 4)), rtol=0, atol=1e-10)
        mixed += 0 < valid.sum() < 8
    assert mixed > 0


def test_example_program_rejects_bad_arguments(example):
    for arguments in ([], ["1", "2"], ["0", "0", "0", "0", "0", "x"], ["0"] * 8,
                      ["0"] * 8 + ["1e"], ["0"] * 6 + [""] * 3):
        result = subprocess.run([str(example), *arguments], capture_output=True, text=True)
        assert result.returncode == 2 and result.stdout == ""
        assert "usage" in result.stderr or "not a number" in result.stderr
