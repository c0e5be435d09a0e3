"""Build messages of the source tree: a missing C compiler or missing Python headers are named by
the project on stderr before anything is translated or compiled, whether setup.py is run
itself or by pip (a wheel or an editable install), so that the cause is the first thing said
rather than lost in pip's output; making an sdist or its metadata needs neither.

The build runs on a copy of setup.py, pyproject.toml and the two modules it loads by path,
without generated/: had the check not stopped it, the build would stop at once with "no
generated robot found" instead of compiling anything.
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
COMPILER_MESSAGE = "kr16-models: cannot build the compiled kernels: no C compiler"
HEADERS_MESSAGE = "kr16-models: cannot build the compiled kernels: no Python headers"
NOTHING_TO_BUILD = "no generated robot found"


@pytest.fixture()
def tree(tmp_path):
    """The files setup.py needs before its first compilation, in a fresh folder."""
    for name in ("setup.py", "pyproject.toml", "README.md", "LICENSE", "MANIFEST.in",
                 "kr16_models/build.py", "kr16_models/layout.py"):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / name, tmp_path / name)
    return tmp_path


def run_setup(tree, command, env, prelude=""):
    """``python setup.py COMMAND`` in ``tree`` (after ``prelude``), its exit code and output."""
    script = (f"{prelude}\nimport runpy, sys\nsys.argv = ['setup.py', *{command!r}]\n"
              "runpy.run_path('setup.py', run_name='__main__')\n")
    return subprocess.run([sys.executable, "-c", script], cwd=tree, env=env,
                          capture_output=True, text=True, timeout=300)


def without_compiler(tmp_path):
    return {**os.environ, "CC": str(tmp_path / "no-such-compiler")}


@pytest.mark.parametrize("command", [["build_ext", "--inplace"], ["bdist_wheel"],
                                     ["editable_wheel"], ["develop"], ["build"]])
def test_a_missing_compiler_is_named_before_any_build(tree, tmp_path, command):
    result = run_setup(tree, command, without_compiler(tmp_path))
    assert result.returncode != 0
    assert COMPILER_MESSAGE in result.stderr and "no-such-compiler" in result.stderr
    # The check came first: the build itself (which would find no robot) never started.
    assert NOTHING_TO_BUILD not in result.stderr + result.stdout


@pytest.mark.parametrize("command", [["sdist"], ["egg_info"]])
def test_an_sdist_needs_no_compiler(tree, tmp_path, command):
    result = run_setup(tree, command, without_compiler(tmp_path))
    assert COMPILER_MESSAGE not in result.stderr
    assert NOTHING_TO_BUILD in result.stderr + result.stdout  # it went on to the build setup


def test_missing_python_headers_are_named_before_any_build(tree, tmp_path):
    """The interpreter's include folder made empty (as without python3-dev): named, with the
    package to install."""
    include = tmp_path / "include"
    include.mkdir()
    prelude = ("import sysconfig\n_paths = sysconfig.get_paths\n"
               "sysconfig.get_paths = lambda *a, **k: "
               f"{{**_paths(*a, **k), 'include': {str(include)!r}}}")
    result = run_setup(tree, ["build_ext", "--inplace"], dict(os.environ), prelude)
    assert result.returncode != 0
    assert HEADERS_MESSAGE in result.stderr
    assert f"{include / 'Python.h'} is missing" in result.stderr
    assert "-dev" in result.stderr
    assert NOTHING_TO_BUILD not in result.stderr + result.stdout


def test_pip_shows_the_missing_compiler(tree, tmp_path):
    """pip's own build of a source tree with one robot (offline, in the test environment): its
    metadata needs no compiler, its wheel fails with the project's message in what pip prints,
    before anything is compiled."""
    skip = shutil.ignore_patterns("*.so", "__pycache__")
    for name in ("kr16_models", "generator", "generated/kr16"):
        shutil.copytree(ROOT / name, tree / name, ignore=skip, dirs_exist_ok=True)
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "--no-index",
         "--wheel-dir", str(tmp_path / "wheels"), str(tree)],
        env=without_compiler(tmp_path), capture_output=True, text=True, timeout=600)
    assert result.returncode != 0
    assert "Preparing metadata (pyproject.toml): finished with status 'done'" in result.stdout
    assert COMPILER_MESSAGE in result.stdout + result.stderr
    assert "Cythonizing" not in result.stdout + result.stderr
