"""Regeneration that cannot go stale: a writer killed at any point of its write phase leaves a
folder the build compiles whole (the previous version or the new one), the next writer cleans
up what it left, ``check`` reports leftovers, the build ignores staging folders, an unwritable
output fails before any derivation, and an unbuilt source tree says how to build it.

The kills run on precomputed files (no derivation is repeated): a child process writes them
with ``write_robot`` and SIGKILLs itself at the k-th file-system step, k drawn from a seeded
generator.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from kr16_models.generator.writer import write_robot
from kr16_models import layout

ROOT = Path(__file__).resolve().parent.parent
KILL_RUNS = 48


def _files(version: str) -> dict:
    """A robot folder's files (a manifest listing them), ``version`` in every text."""
    import hashlib

    texts = {f"kernel_{i}.c": f"/* {version} */\nint k{i};\n" * 200 for i in range(6)}
    manifest = {"robot": "arm", "files": {name: hashlib.sha256(text.encode()).hexdigest()
                                           for name, text in texts.items()}}
    return {**texts, "manifest.json": json.dumps(manifest, indent=2, sort_keys=True) + "\n"}


#: The child: write the new files, killing itself at the k-th os.replace/rmtree/open/fsync/mkdtemp.
_KILLER = textwrap.dedent("""
    import json, os, shutil, signal, sys, tempfile
    sys.path[:0] = [sys.argv[1]]
    from kr16_models.generator import writer
    target, files, k = sys.argv[2], json.loads(open(sys.argv[3]).read()), int(sys.argv[4])
    steps = [0]
    def counted(function):
        def wrapper(*args, **kwargs):
            steps[0] += 1
            if steps[0] == k:
                os.kill(os.getpid(), signal.SIGKILL)
            return function(*args, **kwargs)
        return wrapper
    writer.os.replace = counted(os.replace)
    writer.os.fsync = counted(os.fsync)
    writer.shutil.rmtree = counted(shutil.rmtree)
    writer.tempfile.mkdtemp = counted(tempfile.mkdtemp)
    writer.write_robot(writer.Path(target), files)
    print("steps", steps[0])
""")


def _picked(generated: Path):
    """The files of the folder the build would compile for robot ``arm``."""
    folder = layout.robot_folders(generated)["arm"]
    return {p.name: p.read_text() for p in folder.iterdir()}


def test_killed_writer_leaves_a_whole_folder_for_the_build(tmp_path):
    old, new = _files("old"), _files("new")
    generated = tmp_path / "generated"
    write_robot(generated / "arm", old)
    new_path = tmp_path / "new.json"
    new_path.write_text(json.dumps(new))
    rng = np.random.default_rng(20261216)
    # How many steps a whole write over a folder takes, to draw kill points inside it.
    write_robot(tmp_path / "probe", old)
    probe = subprocess.run([sys.executable, "-c", _KILLER, str(ROOT), str(tmp_path / "probe"),
                            str(new_path), "0"], capture_output=True, text=True, check=True)
    total = int(probe.stdout.split()[-1])
    outcomes = set()
    for run in range(KILL_RUNS):
        k = int(rng.integers(1, total + 1))
        subprocess.run([sys.executable, "-c", _KILLER, str(ROOT), str(generated / "arm"),
                        str(new_path), str(k)], capture_output=True, text=True)
        picked = _picked(generated)
        assert picked in (old, new), f"run {run}, killed at step {k}: a mixed folder"
        outcomes.add("new" if picked == new else "old")
        # The next writer cleans up, whatever was left, and restores the old version.
        write_robot(generated / "arm", old)
        assert _picked(generated) == old
        assert layout.leftovers(generated) == [], f"run {run}: {layout.leftovers(generated)}"
    assert outcomes == {"old", "new"}, "the kill points never reached one side of the swap"


def test_build_ignores_staging_folders_and_uses_the_backup_of_a_cut_swap(tmp_path):
    generated = tmp_path / "generated"
    write_robot(generated / "arm", _files("committed"))
    # A staging folder of an interrupted run, whole and newer: never what the build picks.
    shutil.copytree(generated / "arm", generated / ".arm.new-123-abc")
    (generated / ".arm.new-123-abc" / "kernel_0.c").write_text("stale")
    assert layout.robot_folders(generated) == {"arm": generated / "arm"}
    # A swap cut between its renames: the previous version, whole, is compiled.
    os.replace(generated / "arm", generated / ".arm.old")
    assert layout.robot_folders(generated) == {"arm": generated / ".arm.old"}
    assert layout.leftovers(generated) == [generated / ".arm.new-123-abc",
                                           generated / ".arm.old"]


def test_build_refuses_a_folder_that_is_not_its_manifest(tmp_path):
    generated = tmp_path / "generated"
    write_robot(generated / "arm", _files("committed"))
    (generated / "arm" / "kernel_3.c").write_text("edited by hand")
    with pytest.raises(layout.LayoutError, match=r"kernel_3\.c is not the file its manifest "
                                                 r"lists: regenerate it with `kr16-models "
                                                 r"generate arm`"):
        layout.robot_folders(generated)


def test_committed_generated_folder_is_what_the_build_compiles():
    folders = layout.robot_folders(ROOT / "generated")
    assert folders == {p.name: p for p in (ROOT / "generated").iterdir()
                       if (p / "manifest.json").is_file() and not p.name.startswith(".")}


def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "kr16_models.generator.cli", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600,
                          env=dict(os.environ, **(env or {})))


def test_check_reports_leftovers(tmp_path):
    from kr16_models.generator.description import load
    from kr16_models.generator.pipeline import generate
    from test_generation import write_arm

    path = write_arm(tmp_path, "planar_std", name="arm2")
    write_robot(tmp_path / "out" / "arm2", generate(load(path)))
    assert _cli("check", str(path), "--output", str(tmp_path / "out"), "--quiet").returncode == 0
    (tmp_path / "out" / ".arm2.new-99999-x").mkdir()
    result = _cli("check", str(path), "--output", str(tmp_path / "out"), "--quiet")
    assert result.returncode == 1
    assert f"{tmp_path / 'out' / '.arm2.new-99999-x'}: left by an interrupted" in result.stdout
    assert "arm2: up to date" in result.stdout


def test_unwritable_output_fails_before_any_derivation(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = _cli("generate", "puma560", "--output", str(blocker / "sub"))
    assert result.returncode == 2
    assert result.stderr.startswith(f"error: --output: cannot write into {blocker / 'sub'}")
    assert "deriving" not in result.stderr


def test_unbuilt_source_tree_says_how_to_build(tmp_path):
    """The package's sources without their compiled modules, imported with no site packages
    (so no installed copy answers instead): the error says what to run."""
    shutil.copytree(ROOT / "kr16_models", tmp_path / "kr16_models",
                    ignore=shutil.ignore_patterns("*.so", "*.pyd", "__pycache__"))
    (tmp_path / "setup.py").write_text("")
    numpy_parent = str(Path(np.__file__).resolve().parent.parent)
    script = (f"import sys; sys.path[:0] = [{str(tmp_path)!r}, {numpy_parent!r}]\n"
              "from kr16_models import KR16\n")
    result = subprocess.run([sys.executable, "-S", "-c", script], capture_output=True, text=True)
    assert result.returncode == 1
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: kr16_models: the compiled module 'ikine_select' is not "
                           "built in"), last
    assert "`pip install -e .`" in last


def test_a_live_writer_is_waited_for_and_its_staging_kept(tmp_path):
    """A second writer waits for the lock; the staging folder of the live one is not touched."""
    import threading

    from kr16_models.generator.writer import robot_lock

    generated = tmp_path / "generated"
    write_robot(generated / "arm", _files("old"))
    live = generated / ".arm.new-live"
    done = threading.Event()
    with robot_lock(generated / "arm"):
        live.mkdir()
        second = threading.Thread(target=lambda: (write_robot(generated / "arm", _files("new")),
                                                  done.set()))
        second.start()
        assert not done.wait(0.5), "the second writer did not wait for the lock"
        assert live.is_dir()
        live.rmdir()  # the live writer finishes
    second.join(30)
    assert done.is_set() and _picked(generated) == _files("new")


def _setup_py(env=None, patch=""):
    script = (f"import runpy, sys, sysconfig\n{patch}\n"
              f"sys.argv = ['setup.py', 'build_ext']\n"
              f"runpy.run_path({str(ROOT / 'setup.py')!r}, run_name='__main__')\n")
    return subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, timeout=600, env=dict(os.environ, **(env or {})))


def test_build_names_a_missing_compiler_first():
    result = _setup_py(env={"CC": "no-such-compiler"})
    assert result.returncode != 0
    assert result.stderr.splitlines()[0] == (
        "kr16-models: cannot build the compiled kernels: no C compiler: `no-such-compiler` was "
        "not found; install one (Debian/Ubuntu: apt-get install build-essential) or set CC")


def test_build_names_missing_python_headers_first(tmp_path):
    patch = (f"paths = sysconfig.get_paths()\n"
             f"sysconfig.get_paths = lambda *a, **k: dict(paths, include={str(tmp_path)!r})")
    result = _setup_py(patch=patch)
    assert result.returncode != 0
    assert result.stderr.splitlines()[0].startswith(
        f"kr16-models: cannot build the compiled kernels: no Python headers: "
        f"{tmp_path / 'Python.h'} is missing; install them")
