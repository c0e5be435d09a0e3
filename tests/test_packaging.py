"""The package as a user gets it: sdist and wheel by ``python -m build``, the wheel installed in a
fresh virtual environment outside the source tree, and there an arm of one's own generated,
compiled and imported, checked against the numpy reference.

One test, since every step needs the one before; it builds every shipped robot (the wheel) and
one small arm, so it is the slowest test of the suite.
"""

import os
import re
import subprocess
import sys
import tarfile
import textwrap
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TWO_LINK = ROOT / "tests" / "data" / "two_link.toml"

_CHECK_ARM = textwrap.dedent("""
    import sys
    from pathlib import Path
    import numpy as np
    import kr16_models
    from kr16_models import Robot, reference
    assert Path(kr16_models.__file__).resolve().is_relative_to(Path(sys.prefix).resolve())
    robot = Robot("two_link")
    assert Robot.from_description(sys.argv[1]).n == 2  # the cache entry `build` made
    rng = np.random.default_rng(0)
    error = 0.0
    for q in robot.random_q(100, rng):
        qd, qdd = rng.normal(size=2), rng.normal(size=2)
        error = max(error,
                    np.abs(robot.fkine(q) - reference.fkine(robot.model, q)).max(),
                    np.abs(robot.inertia(q) - reference.inertia(robot.model, q)).max(),
                    np.abs(robot.rne(q, qd, qdd) - reference.rne(robot.model, q, qd, qdd)).max())
    print(robot.n, error)
""")

_RUNTIME_ONLY = textwrap.dedent("""
    import sys
    from kr16_models import KR16, Robot
    from kr16_models.build import BuildError
    print(KR16().fkine([0.0] * 6)[:3, 3].round(3).tolist(), "sympy" in sys.modules)
    try:
        Robot.from_description(sys.argv[1])
    except BuildError as error:
        print(error)
""")


def _run(command, cwd, env, check=True):
    result = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    if check and result.returncode:
        raise AssertionError(f"{' '.join(map(str, command))} failed ({result.returncode}):\n"
                             f"{result.stdout[-3000:]}\n{result.stderr[-3000:]}")
    return result


def test_the_wheel_installs_elsewhere_and_builds_an_arm_of_ones_own(tmp_path):
    # Nothing of the source tree may leak into the installed environment.
    env = {key: value for key, value in os.environ.items()
           if key not in ("PYTHONPATH", "PYTHONHOME", "PYTHONDONTWRITEBYTECODE")}
    dist = tmp_path / "dist"
    built = _run([sys.executable, "-m", "build", "--outdir", str(dist), str(ROOT)], tmp_path, env)
    # No warning from the project's configuration (setuptools, MANIFEST.in, Cython, the C).
    warnings = [line for line in (built.stdout + built.stderr).splitlines()
                if re.search(r"warning", line, re.IGNORECASE)]
    assert warnings == []

    (sdist,), (wheel,) = dist.glob("*.tar.gz"), dist.glob("*.whl")
    with tarfile.open(sdist) as archive:
        names = {name.split("/", 1)[1] for name in archive.getnames() if "/" in name}
    shipped = sorted(path.parent.name for path in (ROOT / "generated").glob("*/manifest.json"))
    for robot in shipped:
        assert {f"generated/{robot}/manifest.json", f"generated/{robot}/kernel_math.h",
                f"generated/{robot}/_{robot}.pyx", f"generated/{robot}/_{robot}_kernels.pxd"} <= names
    assert {"LICENSE", "kr16_models/_checks.pxd", "kr16_models/_checks.pyx",
            "tests/data/two_link.toml", "benchmarks/bench.py", "benchmarks/pinocchio_loop.cpp",
            "benchmarks/atan2_calls.c"} <= names
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
        modules = [name for name in names if name.endswith((".so", ".pyd"))]
        assert {"kr16_models/_checks.pxd", "kr16_models/generator/templates/kernel_math.h",
                "kr16_models/generator/descriptions/kr16.toml", "kr16_models/generator/cli.py",
                "kr16_models/build.py"} <= names
        # One top-level name, the package's own: the generator lives inside it.
        assert {name.split("/")[0] for name in names if ".dist-info/" not in name} == {
            "kr16_models"}
        assert any(name.endswith(".dist-info/licenses/LICENSE") for name in names)
        # The package's own modules and one per shipped robot.
        assert sorted(Path(name).name.split(".")[0] for name in modules) == sorted(
            ["_checks", "_integrate", "ikine_select"] + [f"_{robot}" for robot in shipped])
        for name in modules:  # built without debug information
            assert b".debug_info" not in archive.read(name), name

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    python = venv / ("Scripts" if os.name == "nt" else "bin") / "python"
    command = venv / ("Scripts" if os.name == "nt" else "bin") / "kr16-models"
    work = tmp_path / "work"
    work.mkdir()
    env["KR16_MODELS_CACHE"] = str(tmp_path / "cache")

    # The runtime alone: no SymPy; a command that needs it names the extra.
    _run([python, "-m", "pip", "install", "--quiet", str(wheel)], work, env)
    runtime = _run([python, "-c", _RUNTIME_ONLY, str(TWO_LINK)], work, env)
    pose, refusal = runtime.stdout.splitlines()
    assert pose == "[1.768, 0.0, 0.64] False"
    assert refusal.startswith("generating a model needs sympy") and "kr16-models[generate]" in refusal
    refused = _run([command, "generate", str(TWO_LINK), "--output", "gen"], work, env,
                   check=False)
    assert refused.returncode == 2 and "kr16-models[generate]" in refused.stderr

    # With the generate extra: generate, build into the cache, import, compare. A user's own
    # generator.py in the working folder (first on sys.path of `python -c`) is not the
    # generator: it raises if anything imports it.
    _run([python, "-m", "pip", "install", "--quiet", f"{wheel}[generate]"], work, env)
    (work / "generator.py").write_text("raise ImportError('the user generator.py was imported')\n")
    _run([command, "generate", str(TWO_LINK), "--output", "gen", "--quiet"], work, env)
    assert (work / "gen" / "two_link" / "manifest.json").is_file()
    _run([command, "build", "gen", "--quiet"], work, env)
    checked = _run([python, "-c", _CHECK_ARM, str(TWO_LINK)], work, env)
    joints, error = checked.stdout.split()
    assert joints == "2" and float(error) < 1e-12
