"""The internal entry points that call a kernel through its capsule (``_integrate.rk4``,
``ikine_select.Solver``) call only a kernel of the signature they read and write: each capsule is
named by its kernel's signature, and every array the C reads is checked at that size."""

import json

import numpy as np
import pytest

from kr16_models import Robot, ikine_select
from kr16_models import _integrate
from kr16_models.naming import batch_capsule_name, capsule_name
from conftest import compiled_robots


@pytest.mark.parametrize("name", compiled_robots())
def test_every_capsule_is_named_by_its_signature(name):
    module = Robot(name)._kernels
    layout = json.loads(module.KERNELS)
    assert set(module.CAPSULES) == set(layout)
    for kernel, arguments in layout.items():
        # Forward dynamics alone can fail (M(q) singular): its C function returns a status.
        assert arguments["returns"] == ("int" if kernel.startswith("accel") else "void"), kernel
        expected = capsule_name(
            kernel, [(a["name"], a["size"]) for a in arguments["inputs"]],
            [(a["name"], int(np.prod(a["shape"]))) for a in arguments["outputs"]],
            arguments["returns"])
        assert f"{expected}\"" in repr(module.CAPSULES[kernel]).replace("'", '"'), kernel
        assert expected.endswith(":int") == (arguments["returns"] == "int"), kernel


@pytest.mark.parametrize("name", compiled_robots())
def test_every_batch_capsule_is_named_by_its_signature(name):
    """BATCH_CAPSULES: each batch kernel named by its signature, the per-state arguments sized
    [count,...] and the shared ones as they are."""
    module = Robot(name)._kernels
    layout = json.loads(module.KERNELS)
    assert set(module.BATCH_CAPSULES) == set(layout)
    for kernel, arguments in layout.items():
        expected = batch_capsule_name(
            kernel, [(a["name"], a["size"], a["batched"]) for a in arguments["inputs"]],
            [(a["name"], int(np.prod(a["shape"]))) for a in arguments["outputs"]])
        assert f"{expected}\"" in repr(module.BATCH_CAPSULES[kernel]).replace("'", '"'), kernel
        assert expected.startswith(f"kr16_models.batch.{kernel}(count,")
        for a in arguments["inputs"]:
            size = f"[count,{a['size']}]" if a["batched"] else f"[{a['size']}]"
            assert f"{a['name']}{size}" in expected, (kernel, a["name"])


def test_batch_capsule_name_refuses_what_is_not_a_signature():
    assert (batch_capsule_name("fkine", [("q", 6, True), ("base", 16, False)], [("T", 16)])
            == "kr16_models.batch.fkine(count,q[count,6],base[16])->(T[count,16])")
    with pytest.raises(TypeError, match="kernel: expected a kernel's name"):
        batch_capsule_name("a b", [("q", 6, True)], [("T", 16)])
    with pytest.raises(TypeError, match="inputs: expected a list of .name, number of doubles, "
                                        "per state. triples"):
        batch_capsule_name("fkine", [("q", 6)], [("T", 16)])
    with pytest.raises(TypeError, match="inputs"):
        batch_capsule_name("fkine", [("q", 0, True)], [("T", 16)])
    with pytest.raises(TypeError, match="outputs: expected a list of .name, number of doubles. "
                                        "pairs"):
        batch_capsule_name("fkine", [("q", 6, True)], [("T", 16, True)])


def test_solver_refuses_a_batch_capsule_of_another_signature():
    robot = Robot("kr16")
    capsules, batches = robot._kernels.CAPSULES, robot._kernels.BATCH_CAPSULES
    with pytest.raises(ValueError, match=r"capsule: expected the kernel kr16_models\.batch\."
                                         r"ikine\(count,T\[count,16\],q_ref\[count,6\],"
                                         r"base\[16\],tool\[16\]\)"):
        ikine_select.Solver(capsules["ikine"], 8, *_solver_arguments(robot),
                            batch=batches["ikine_nominal"])
    with pytest.raises(ValueError, match=r"kr16_models\.batch\.ikine_nominal"):
        ikine_select.Solver(capsules["ikine_nominal"], 8, *_solver_arguments(robot),
                            frames=False, batch=capsules["ikine_nominal"])  # single-state one


def _rk4_arguments(robot, **changes):
    n = robot.model.n
    arguments = dict(capsule=robot._kernels.CAPSULES["accel"], q0=np.zeros(n), qd0=np.zeros(n),
                     t=np.linspace(0, 0.01, 3), tau=np.zeros((3, n)), f_ext=np.zeros(6),
                     parameters=robot._parameters, gravity=robot._gravity0, base=robot._base,
                     tool=robot._tool)
    arguments.update(changes)
    return arguments


def test_rk4_runs_with_the_accel_capsule():
    robot = Robot("kr16")
    Q, QD, QDD, failed = _integrate.rk4(**_rk4_arguments(robot))
    assert failed == -1 and Q.shape == (3, 6) and np.all(np.isfinite(QDD))


@pytest.mark.parametrize("change, message", [
    (lambda r: {"capsule": r._kernels.CAPSULES["fkine"]},
     r"capsule: expected the kernel kr16_models\.kernel\.accel\(q\[6\].*got the capsule "
     r"kr16_models\.kernel\.fkine\("),
    (lambda r: {"capsule": 42}, r"capsule: expected the kernel .*got int"),
    (lambda r: {"parameters": r._parameters[:-1]}, r"capsule: expected the kernel .*"
                                                   r"parameters\[83\]"),
    (lambda r: {"q0": np.zeros(5)}, r"q0: expected shape \(6,\), got \(5,\)"),
    (lambda r: {"gravity": np.zeros(2)}, r"gravity: expected shape \(3,\), got \(2,\)"),
    (lambda r: {"base": np.eye(3)}, r"base: expected shape \(16,\), got \(9,\)"),
    (lambda r: {"tau": np.zeros((2, 6))}, r"t, tau: expected T >= 1 times and \(T, n\) torques"),
    (lambda r: {"t": np.zeros(0), "tau": np.zeros((0, 6))}, r"t, tau: expected T >= 1"),
])
def test_rk4_refuses_what_it_would_read_out_of_bounds(change, message):
    robot = Robot("kr16")
    with pytest.raises(ValueError, match=message):
        _integrate.rk4(**_rk4_arguments(robot, **change(robot)))


def _solver_arguments(robot, n=None):
    n = n or robot.model.n
    return (np.full(n, -np.pi), np.full(n, np.pi), np.zeros(n, np.uint8), np.ones(n), np.zeros(n))


def test_solver_refuses_a_capsule_of_another_signature():
    robot = Robot("kr16")
    capsules = robot._kernels.CAPSULES
    with pytest.raises(ValueError, match=r"capsule: expected the kernel kr16_models\.kernel\."
                                         r"ikine\(T\[16\],q_ref\[6\],base\[16\],tool\[16\]\)"):
        ikine_select.Solver(capsules["accel"], 8, *_solver_arguments(robot))
    with pytest.raises(ValueError, match=r"q_ref\[5\]"):
        ikine_select.Solver(capsules["ikine"], 8, *_solver_arguments(robot, 5))
    with pytest.raises(ValueError, match=r"solutions\[42\]"):  # 7 branches: a wrong count
        ikine_select.Solver(capsules["ikine"], 7, *_solver_arguments(robot))
    with pytest.raises(ValueError, match=r"ikine_nominal\(T\[16\],q_ref\[6\]\)"):
        ikine_select.Solver(capsules["ikine"], 8, *_solver_arguments(robot), frames=False)
    limits = list(_solver_arguments(robot))
    limits[3] = np.ones(5)
    with pytest.raises(ValueError, match=r"weights: expected shape \(6,\), got \(5,\)"):
        ikine_select.Solver(capsules["ikine"], 8, *limits)


@pytest.mark.parametrize("base", [np.eye(3), np.eye(4, dtype=np.float32), np.eye(8)[:4, :4],
                                  np.asfortranarray(np.eye(4))[:, ::-1], np.eye(4).astype(">f8"),
                                  np.eye(4)[None], None])
def test_solver_refuses_frames_it_would_misread(base):
    robot = Robot("kr16")
    solver = ikine_select.Solver(robot._kernels.CAPSULES["ikine"], 8, *_solver_arguments(robot))
    T = robot.fkine(np.zeros(6))
    with pytest.raises(ValueError, match=r"base: expected a C-contiguous float64 \(4, 4\) array"):
        solver.nearest(T, None, base, np.eye(4))
    with pytest.raises(ValueError, match=r"tool: expected a C-contiguous float64 \(4, 4\) array"):
        solver.all(T, None, np.eye(4), base)
    from kr16_models.ikine import _RESULT, AllSolutions

    solver = ikine_select.Solver(robot._kernels.CAPSULES["ikine"], 8, *_solver_arguments(robot),
                                 result=_RESULT)
    with pytest.raises(ValueError, match=r"base: expected a C-contiguous float64 \(4, 4\) array"):
        ikine_select.Bound(solver, base, np.eye(4), AllSolutions)


def test_bound_solver_refuses_what_it_cannot_build():
    robot = Robot("kr16")
    capsule = robot._kernels.CAPSULES["ikine"]
    plain = ikine_select.Solver(capsule, 8, *_solver_arguments(robot))
    with pytest.raises(ValueError, match="solution: this Solver was made without result="):
        plain.solution(robot.fkine(np.zeros(6)), None, np.eye(4), np.eye(4))
    with pytest.raises(ValueError, match="solver: made without result="):
        ikine_select.Bound(plain, np.eye(4), np.eye(4), tuple)
    with pytest.raises(TypeError, match="result: expected a tuple subclass first"):
        ikine_select.Solver(capsule, 8, *_solver_arguments(robot), result=(list, 0, 1, 2, 4))
    from kr16_models.ikine import _RESULT

    solver = ikine_select.Solver(capsule, 8, *_solver_arguments(robot), result=_RESULT)
    with pytest.raises(TypeError, match="all_result: expected a tuple subclass"):
        ikine_select.Bound(solver, np.eye(4), np.eye(4), dict)


def test_solver_refuses_a_batch_fkine_it_cannot_use():
    robot = Robot("kr16")
    capsules, batches = robot._kernels.CAPSULES, robot._kernels.BATCH_CAPSULES
    with pytest.raises(ValueError, match="fkine_batch: given without fkine"):
        ikine_select.Solver(capsules["ikine"], 8, *_solver_arguments(robot),
                            fkine_batch=batches["fkine"])
    with pytest.raises(ValueError, match=r"capsule: expected the kernel kr16_models\.batch\."
                                         r"fkine\(count,q\[count,6\],base\[16\],tool\[16\]\)"
                                         r"->\(T\[count,16\]\), got the capsule "
                                         r"kr16_models\.batch\.fkine_nominal"):
        ikine_select.Solver(capsules["ikine"], 8, *_solver_arguments(robot),
                            fkine=capsules["fkine"], fkine_batch=batches["fkine_nominal"])
    with pytest.raises(ValueError, match=r"kr16_models\.batch\.fkine_nominal"):
        ikine_select.Solver(capsules["ikine_nominal"], 8, *_solver_arguments(robot),
                            frames=False, fkine=capsules["fkine_nominal"],
                            fkine_batch=capsules["fkine_nominal"])  # the single-state one
