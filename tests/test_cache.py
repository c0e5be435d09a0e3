"""A user's own arm through the per-user cache (kr16_models.cache), and robots in other processes.

The arm is tests/data/two_link.toml, generated and compiled once per test session into a
temporary cache; its kernels are checked against the numpy reference.
"""

import copy
import json
import os
import pickle
import re
import subprocess
import sys
import textwrap
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np
import pytest

from conftest import KERNEL_ATOL, random_rigid
from kr16_models import KR16, Robot
from kr16_models import build as kernel_build
from kr16_models import cache
from kr16_models import reference

DATA = Path(__file__).resolve().parent / "data"
TWO_LINK = DATA / "two_link.toml"
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def user_cache(tmp_path_factory):
    """A fresh cache for this module's tests (and for the processes they start)."""
    folder = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(cache.CACHE_VARIABLE, str(folder))
        yield folder


@pytest.fixture(scope="module")
def two_link(user_cache):
    return Robot.from_description(TWO_LINK, progress=False)


def _entries(folder):
    return sorted(p.name for p in Path(folder).iterdir() if (p / "entry.json").is_file())


def _variant(tmp_path, name, **replacements):
    """A copy of the two-link description with some lines replaced."""
    text = TWO_LINK.read_text()
    for old, new in replacements.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def _check_against_reference(robot, rng, states=200):
    model = robot.model
    q = robot.random_q(states, rng)
    qd, qdd = rng.normal(size=q.shape), rng.normal(size=q.shape)
    base, tool = robot.base, robot.tool
    for i in range(states):
        np.testing.assert_allclose(robot.fkine(q[i]), base @ reference.fkine(model, q[i]) @ tool,
                                   rtol=0, atol=KERNEL_ATOL)
        np.testing.assert_allclose(robot.inertia(q[i]), reference.inertia(model, q[i]),
                                   rtol=0, atol=KERNEL_ATOL)
        np.testing.assert_allclose(robot.rne(q[i], qd[i], qdd[i]),
                                   reference.rne(model, q[i], qd[i], qdd[i]),
                                   rtol=0, atol=KERNEL_ATOL)


def test_an_arm_of_ones_own_is_built_once_and_matches_the_reference(two_link, user_cache):
    assert two_link.n == 2 and two_link.name == "two_link"
    _check_against_reference(two_link, np.random.default_rng(0))
    # At the zero pose the planar arm is stretched along x: a1 + a2 from the base.
    np.testing.assert_allclose(two_link.fkine([0.0, 0.0])[:3, 3], [0.7, 0.0, 0.0], atol=1e-15)
    entries = _entries(user_cache)
    stamp = (user_cache / entries[0] / "entry.json").stat().st_mtime_ns
    again = Robot.from_description(TWO_LINK, progress=False)
    assert again._kernels is two_link._kernels
    assert _entries(user_cache) == entries and len(entries) == 1
    assert (user_cache / entries[0] / "entry.json").stat().st_mtime_ns == stamp
    # The entry holds the generated folder and the description's text.
    entry = user_cache / entries[0]
    assert (entry / "generated" / "two_link" / "manifest.json").is_file()
    assert (entry / "source" / "two_link.toml").read_text() == TWO_LINK.read_text()


def test_robot_by_name_finds_the_newest_built_arm_and_two_versions_coexist(two_link, user_cache,
                                                                           tmp_path):
    longer = Robot.from_description(_variant(tmp_path, "two_link", **{"a = 0.3": "a = 0.35"}),
                                    progress=False)
    assert longer._kernels.__name__ != two_link._kernels.__name__
    assert longer._kernels.__name__.startswith("_two_link_")
    np.testing.assert_allclose(longer.fkine([0.0, 0.0])[0, 3], 0.75, atol=1e-15)
    np.testing.assert_allclose(two_link.fkine([0.0, 0.0])[0, 3], 0.7, atol=1e-15)
    _check_against_reference(longer, np.random.default_rng(1), states=50)
    assert Robot("two_link")._kernels is longer._kernels
    with pytest.raises(ValueError, match="from_description"):
        Robot("no_such_arm")


def test_a_built_arm_loads_without_a_compiler(two_link, monkeypatch, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    again = Robot.from_description(TWO_LINK, progress=False)
    assert again._kernels is two_link._kernels
    # A description never built needs the compiler, and the message says what to install.
    with pytest.raises(kernel_build.BuildError, match="no C compiler: .* was not found; install one"):
        Robot.from_description(_variant(tmp_path, "other", **{"a = 0.4": "a = 0.45"}),
                               progress=False)


def test_missing_python_headers_are_named(tmp_path):
    with pytest.raises(kernel_build.BuildError, match=r"no Python headers: .* apt-get install python3\.\d+-dev"):
        kernel_build.check_toolchain(python_include=tmp_path)


def test_bad_description_files_name_the_problem(tmp_path, user_cache):
    with pytest.raises(ValueError, match="path: expected a description file ending in .toml"):
        Robot.from_description(tmp_path / "arm.yaml")
    with pytest.raises(ValueError, match="cannot be read"):
        Robot.from_description(tmp_path / "missing.toml")
    bad_name = _variant(tmp_path, "bad", **{'name = "two_link"': 'name = "Two Link; rm"'})
    with pytest.raises(ValueError, match="name: must be a lowercase identifier"):
        Robot.from_description(bad_name)
    bad_field = _variant(tmp_path, "bad_field", **{"a = 0.4": 'a = "x"'})
    with pytest.raises(ValueError, match=re.escape(f"{bad_field}: joints[0].a: must be a number")):
        Robot.from_description(bad_field, progress=False)
    with pytest.raises(TypeError, match="options: a TOML description takes no import options"):
        Robot.from_description(TWO_LINK, tip="flange")
    assert not list(user_cache.glob("*Two*"))


def test_an_interrupted_build_leaves_no_entry(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.CACHE_VARIABLE, str(tmp_path))

    def interrupted(description, staging, progress, origin=None):
        (staging / "source").mkdir()
        (staging / "source" / "half-written.toml").write_text(description.text[:100])
        raise KeyboardInterrupt

    monkeypatch.setattr(cache, "_generate_into", interrupted)
    with pytest.raises(KeyboardInterrupt):
        Robot.from_description(TWO_LINK, progress=False)
    assert _entries(tmp_path) == []
    assert [p.suffix for p in (tmp_path / ".staging").iterdir()] == [".lock"]


def test_abandoned_staging_is_removed_and_live_staging_kept(tmp_path):
    finished = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True)
    dead_pid = int(finished.stdout)
    running = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        host = cache._staging_tag().split(".")[0]
        module = "_arm_0123_4567"
        dead = tmp_path / f"{module}.{host}.{dead_pid}.aaaa"
        live = tmp_path / f"{module}.{host}.{running.pid}.bbbb"
        other_host = tmp_path / f"{module}.elsewhere.{dead_pid}.cccc"
        for folder in (dead, live, other_host):
            folder.mkdir()
        cache._remove_abandoned_staging(tmp_path, module)
        assert not dead.exists() and live.is_dir() and other_host.is_dir()
    finally:
        running.kill()
        running.wait()


def test_publishing_over_an_entry_keeps_the_first(tmp_path):
    published, staging = tmp_path / "_arm_1", tmp_path / "staging"
    for folder, content in ((published, "first"), (staging, "second")):
        folder.mkdir()
        (folder / "entry.json").write_text(content)
    assert cache.publish(staging, published) == published
    assert (published / "entry.json").read_text() == "first" and not staging.exists()


# Pickling and copies ------------------------------------------------------------------------
def _state_of(robot):
    return robot.parameters, robot.base, robot.tool, robot.gravity


def _changed(robot, rng):
    robot = robot.with_payload(1.5, [0.0, 0.02, 0.05])
    robot.base = random_rigid(rng)
    robot.tool = random_rigid(rng, 0.1)
    robot.gravity = [0.0, 0.5, -9.8]
    return robot


def _outputs(robot, rng_seed=3):
    rng = np.random.default_rng(rng_seed)
    q = robot.random_q(20, rng)
    qd = rng.normal(size=q.shape)
    return robot.fkine(q), robot.rne(q, qd, qd), robot.jacob0(q)


def _assert_same_robot(a, b):
    assert type(a) is type(b) and a.name == b.name
    for x, y in zip(_state_of(a), _state_of(b)):
        np.testing.assert_array_equal(x, y)
    assert a.specialised == b.specialised
    for x, y in zip(_outputs(a), _outputs(b)):
        np.testing.assert_array_equal(x, y)


def test_a_shipped_robot_pickles_with_its_run_time_state():
    original = _changed(KR16(), np.random.default_rng(5))
    data = pickle.dumps(original)
    restored = pickle.loads(data)
    _assert_same_robot(original, restored)
    assert restored._kernels is original._kernels  # the shipped module itself
    assert b"kr16.toml" not in data and len(data) < 20_000


def test_a_robot_pickles_after_its_inverse_kinematics_ran():
    """The solver ikine caches on the robot is not carried: it is made again on first use."""
    original = KR16()
    T = original.fkine(original.random_q(5, np.random.default_rng(7)))
    solution = original.ikine(T)
    restored = pickle.loads(pickle.dumps(original))
    np.testing.assert_array_equal(restored.ikine(T).q, solution.q)


def test_a_users_arm_pickles_as_its_description_text(two_link):
    original = _changed(two_link, np.random.default_rng(6))
    data = pickle.dumps(original)
    assert TWO_LINK.read_text().encode() in data and str(DATA).encode() not in data
    restored = pickle.loads(data)
    _assert_same_robot(original, restored)
    assert restored._kernels is two_link._kernels


def test_deepcopy_is_independent_and_copy_shares_nothing_mutable():
    original = _changed(KR16(), np.random.default_rng(7))
    deep = copy.deepcopy(original)
    _assert_same_robot(original, deep)
    deep.tool = np.eye(4)
    deep.parameters = KR16().parameters
    assert not np.array_equal(original.tool, deep.tool)
    assert "fkine" in KR16().specialised and deep._kernels is original._kernels
    shallow = copy.copy(original)
    _assert_same_robot(original, shallow)


def _worker_outputs(robot):
    return robot.name, _outputs(robot)


def test_a_process_pool_maps_over_shipped_and_own_robots(two_link):
    robots = [_changed(KR16(), np.random.default_rng(8)),
              _changed(two_link, np.random.default_rng(9)), Robot("puma560")]
    # spawn: the workers start empty, so they import every module again (from the cache).
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        results = list(pool.map(_worker_outputs, robots))
    for robot, (name, outputs) in zip(robots, results):
        assert name == robot.name
        for x, y in zip(outputs, _outputs(robot)):
            np.testing.assert_array_equal(x, y)


_UNPICKLE = textwrap.dedent("""
    import pickle, sys
    import numpy as np
    robot = pickle.loads(open(sys.argv[1], "rb").read())
    rng = np.random.default_rng(3)
    q = robot.random_q(20, rng)
    qd = rng.normal(size=q.shape)
    with open(sys.argv[2], "wb") as stream:
        pickle.dump((robot.fkine(q), robot.rne(q, qd, qd), robot.jacob0(q)), stream)
""")

_BUILD_SHADOW = textwrap.dedent("""
    import json, sys
    from kr16_models import Robot
    own = Robot.from_description(sys.argv[1], progress=False)
    shipped = Robot("kr16")
    print(json.dumps({"own": [own.n, own._kernels.__name__],
                      "shipped": [shipped.n, shipped._kernels.__name__],
                      "x": own.fkine([0.0, 0.0])[0, 3]}))
""")


def _environment(cache_folder):
    return {**os.environ, cache.CACHE_VARIABLE: str(cache_folder),
            "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}


def test_another_machine_rebuilds_a_pickled_arm_into_its_own_cache(two_link, tmp_path):
    original = _changed(two_link, np.random.default_rng(10))
    (tmp_path / "robot.pickle").write_bytes(pickle.dumps(original))
    other_cache = tmp_path / "other-cache"
    subprocess.run([sys.executable, "-c", _UNPICKLE, str(tmp_path / "robot.pickle"),
                    str(tmp_path / "out.pickle")], env=_environment(other_cache), check=True,
                   capture_output=True)
    for x, y in zip(pickle.loads((tmp_path / "out.pickle").read_bytes()), _outputs(original)):
        np.testing.assert_array_equal(x, y)
    assert _entries(other_cache) == [two_link._kernels.__name__]


def test_two_processes_building_one_arm_both_succeed_and_nothing_is_shadowed(tmp_path):
    # An arm named like a shipped robot, built by two processes at once into an empty cache.
    arm = _variant(tmp_path, "kr16", **{'name = "two_link"': 'name = "kr16"'})
    shared = tmp_path / "shared-cache"
    processes = [subprocess.Popen([sys.executable, "-c", _BUILD_SHADOW, str(arm)],
                                  env=_environment(shared), stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = []
    for process in processes:
        out, err = process.communicate(timeout=600)
        assert process.returncode == 0, err
        results.append(json.loads(out))
    assert results[0] == results[1]
    own_n, own_module = results[0]["own"]
    assert own_n == 2 and own_module.startswith("_kr16_") and results[0]["x"] == pytest.approx(0.7)
    assert results[0]["shipped"] == [6, "kr16_models._kr16"]
    assert _entries(shared) == [own_module]
    assert [p.suffix for p in (shared / ".staging").iterdir()] == [".lock"]
