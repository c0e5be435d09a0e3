"""URDF in and out: ``kr16-models import-urdf`` and the chain form of the description, checked
against the shipped KR 16-2 and against Pinocchio's own URDF parser; ``Robot.to_urdf``.

Four URDF files in tests/data/ are imported, generated and compiled once per session into a
temporary folder (several minutes: generation and compilation of two 6- and a 7-joint arm): the
KR 16-2 as the ROS-Industrial description writes it, the same arm with its wrist joints placed
elsewhere on their axes (kinematics only), a 7-joint iiwa-like arm with fixed links to merge,
and a 4-joint arm with prismatic joints on skew axes.
"""

import importlib.util
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from kr16_models.generator.cli import main as cli
from kr16_models.generator.description import load
from kr16_models.generator.pipeline import generate_all
from kr16_models.generator.urdf import URDFError, import_urdf
from kr16_models.generator.writer import write_robot
from kr16_models import Robot
from kr16_models.model import RobotModel

import pinocchio as pin  # the test extra's `pin`: a missing one fails, never skips

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"
#: Imported arms: (URDF file, robot name, tip link).
ARMS = {"kr16_urdf": ("kr16_2.urdf", "tool0"), "arm7_urdf": ("arm7.urdf", "tool0"),
        "rprp_urdf": ("rprp.urdf", "tip"),
        "kr16_offset_urdf": ("kr16_2_offset_wrist.urdf", "tool0")}
#: The arms with inertials (the offset-wrist KR 16-2 is kinematics only).
DYNAMIC_ARMS = ["kr16_urdf", "arm7_urdf", "rprp_urdf"]
#: The imported KR 16-2 against the shipped one (same geometry, two derivations).
SAME_ROBOT_ATOL = 1e-12
#: Against Pinocchio, relative to the size of each quantity.
PINOCCHIO_RTOL = 1e-10
STATES = 1000


# Build once per session -----------------------------------------------------------------------
def _compile(folder: Path, robot: str, build: Path):
    """Compile generated/<robot>/ into ``build`` as ``kr16_models._<robot>`` (as setup.py does,
    optimised less: the values do not depend on it) and import it."""
    import json

    import numpy
    from Cython.Build import cythonize
    from setuptools import Distribution, Extension

    manifest = json.loads((folder / "manifest.json").read_text())
    extension = Extension(
        f"kr16_models._{robot}",
        sources=[str(folder / manifest["extension"])] + [str(folder / s)
                                                          for s in manifest["sources"]],
        include_dirs=[str(folder), numpy.get_include()],
        extra_compile_args=["-O1", "-std=c99", "-fno-math-errno"])
    modules = cythonize([extension], include_path=[str(ROOT), str(folder)], quiet=True,
                        build_dir=str(build / "cython"),
                        compiler_directives={"language_level": 3})
    distribution = Distribution({"ext_modules": modules, "script_name": "setup.py"})
    command = distribution.get_command_obj("build_ext")
    command.build_lib, command.build_temp, command.parallel = str(build / "lib"), \
        str(build / "temp"), 2
    distribution.run_command("build_ext")
    path = next((build / "lib" / "kr16_models").glob(f"_{robot}.*"))
    spec = importlib.util.spec_from_file_location(f"kr16_models._{robot}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules[f"kr16_models._{robot}"] = module


@pytest.fixture(scope="session")
def imported(tmp_path_factory):
    """{robot name: description path}, each arm imported with the command line."""
    folder = tmp_path_factory.mktemp("urdf")
    paths = {}
    for name, (urdf, tip) in ARMS.items():
        paths[name] = folder / f"{name}.toml"
        assert cli(["import-urdf", str(DATA / urdf), "--tip", tip, "--name", name,
                    "--output", str(paths[name])]) == 0
    return paths


@pytest.fixture(scope="session")
def generated(imported, tmp_path_factory):
    """The folder the imported arms are generated into (generated/<robot>/ each)."""
    folder = tmp_path_factory.mktemp("generated")
    descriptions = [load(imported[name]) for name in ARMS]
    for description, (files, seconds) in zip(descriptions,
                                             generate_all(descriptions, False, jobs=2)):
        write_robot(folder / description.name, files, seconds)
    return folder


@pytest.fixture(scope="session")
def built(generated):
    """The imported arms compiled: {robot name: Robot}."""
    for name in ARMS:
        _compile(generated / name, name, generated / "build")
    return {name: Robot(name) for name in ARMS}


def _pinocchio(text_or_path):
    if isinstance(text_or_path, Path):
        model = pin.buildModelFromUrdf(str(text_or_path))
    else:
        model = pin.buildModelFromXML(text_or_path)
    return model, model.createData()


def _configuration(model, q):
    """Pinocchio's configuration of the joint values q: a continuous joint is (cos q, sin q)."""
    config = np.empty(model.nq)
    for joint in list(model.joints)[1:]:
        value = q[joint.idx_v]
        if joint.nq == 2:
            config[joint.idx_q:joint.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            config[joint.idx_q] = value
    return config


def _relative(a, b):
    return np.abs(a - b).max() / max(np.abs(b).max(), 1.0)


# The KR 16-2 ----------------------------------------------------------------------------------
def test_kr16_urdf_equals_the_shipped_kr16_at_flange_and_tool0(built, imported, tmp_path, rng):
    robot, shipped = built["kr16_urdf"], Robot("kr16")
    q = shipped.random_q(STATES, rng)
    np.testing.assert_allclose(built["kr16_offset_urdf"].fkine(q), shipped.fkine(q), rtol=0,
                               atol=SAME_ROBOT_ATOL)
    # tool0 is the tip of the import and frame 6 of the shipped DH table.
    np.testing.assert_allclose(robot.fkine(q), shipped.fkine(q), rtol=0, atol=SAME_ROBOT_ATOL)
    # The flange: imported with --tip flange its tool is the flange pose in link 6.
    flange = tmp_path / "flange.toml"
    assert cli(["import-urdf", str(DATA / "kr16_2.urdf"), "--tip", "flange", "--output",
                str(flange)]) == 0
    to_flange = np.array(load(flange).tool.matrix(), dtype=float)
    turn = np.array([[0.0, 0, -1, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])  # Ry(-90 deg)
    np.testing.assert_allclose(robot.link_frames(q)[:, -1] @ to_flange,
                               shipped.fkine(q) @ turn, rtol=0, atol=SAME_ROBOT_ATOL)
    np.testing.assert_allclose(robot.jacob0(q), shipped.jacob0(q), rtol=0, atol=SAME_ROBOT_ATOL)


def test_kr16_urdf_dynamics_equal_the_shipped_estimates(built, rng):
    """The test URDF carries the shipped estimates moved to the URDF link frames, without the
    rotor inertias URDF cannot hold."""
    robot, shipped = built["kr16_urdf"], Robot("kr16")
    q, qd, qdd = shipped.random_q(200, rng), rng.normal(size=(200, 6)), rng.normal(size=(200, 6))
    Ia = shipped.parameters[:, 10]
    np.testing.assert_allclose(robot.inertia(q) + np.diag(Ia), shipped.inertia(q),
                               rtol=0, atol=1e-10)
    np.testing.assert_allclose(robot.rne(q, qd, qdd) + Ia * qdd, shipped.rne(q, qd, qdd),
                               rtol=0, atol=1e-9)


@pytest.mark.parametrize("name", ["kr16_urdf", "kr16_offset_urdf"])
def test_kr16_urdf_has_closed_form_ik_with_the_shipped_solutions(built, name, rng):
    robot, shipped = built[name], Robot("kr16")
    assert "ikine" in robot._kernels.KERNELS
    for q in shipped.random_q(200, rng):
        T = shipped.fkine(q)
        mine, valid, _ = robot.ikine_all(T, q)
        theirs, valid_shipped, _ = shipped.ikine_all(T, q)
        # The same solutions, in a branch order of each derivation's own, each joint angle
        # the same modulo 2 pi (each derivation's atan2 gives its own representative: the
        # chain form's A4 and A6 turn about -x, the DH rows' about z with sign -1).
        assert valid.any() and valid.sum() == valid_shipped.sum()
        for solution in mine[valid]:
            np.testing.assert_allclose(robot.fkine(solution), T, rtol=0, atol=1e-9)
        key = lambda s: tuple(np.round(np.angle(np.exp(1j * s)), 6))
        assert sorted(map(key, mine[valid])) == sorted(map(key, theirs[valid_shipped]))
        best = robot.ikine(T, q)
        assert best.success and np.allclose(best.q, q, atol=1e-7)


# Against Pinocchio ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", DYNAMIC_ARMS)
def test_imported_arm_agrees_with_pinocchio(built, name, rng):
    """FK and J of the tip, M, C, g, rne and aba against pin.buildModelFromUrdf of the same
    file (which merges fixed links as the importer does). Pinocchio has no friction: it is
    taken off the kernels' torques."""
    robot = built[name]
    urdf, tip = ARMS[name]
    model, data = _pinocchio(DATA / urdf)
    assert model.nv == robot.n
    frame = model.getFrameId(tip)
    q = robot.random_q(STATES, rng)
    qd, qdd = rng.normal(size=q.shape), rng.normal(size=q.shape)
    T, J, M = robot.fkine(q), robot.jacob0(q), robot.inertia(q)
    C, g = robot.coriolis(q, qd), robot.gravload(q)
    tau = robot.rne(q, qd, qdd) - robot.friction_torque(qd)
    accel = robot.accel(q, qd, tau + robot.friction_torque(qd))
    for k in range(STATES):
        x = _configuration(model, q[k])
        pin.framesForwardKinematics(model, data, x)
        assert _relative(T[k], data.oMf[frame].homogeneous) < PINOCCHIO_RTOL
        J_pin = pin.computeFrameJacobian(model, data, x, frame, pin.LOCAL_WORLD_ALIGNED)
        assert _relative(J[k], J_pin) < PINOCCHIO_RTOL
        M_pin = pin.crba(model, data, x)
        assert _relative(M[k], np.triu(M_pin) + np.triu(M_pin, 1).T) < PINOCCHIO_RTOL
        assert _relative(C[k], pin.computeCoriolisMatrix(model, data, x, qd[k])) < PINOCCHIO_RTOL
        assert _relative(g[k], pin.computeGeneralizedGravity(model, data, x)) < PINOCCHIO_RTOL
        assert _relative(tau[k], pin.rnea(model, data, x, qd[k], qdd[k])) < PINOCCHIO_RTOL
        assert _relative(accel[k], pin.aba(model, data, x, qd[k], tau[k])) < PINOCCHIO_RTOL


@pytest.mark.parametrize("name", ["kr16", "kr16_mdh", "puma560", "arm7_urdf", "rprp_urdf"])
def test_to_urdf_loads_in_pinocchio_and_agrees(built, name, rng):
    """Any robot written back as URDF (DH robots by splitting each row around its motion):
    Pinocchio's model of the text has the robot's FK, M and rne (rotor inertia and friction,
    which URDF or Pinocchio's rnea cannot hold, set to zero here)."""
    robot = Robot(name)  # a robot of its own: its parameters are changed here
    parameters = robot.parameters
    parameters[:, 10:] = 0.0
    robot.parameters = parameters
    text = robot.to_urdf()
    assert "Not representable in URDF" in text
    model, data = _pinocchio(text)
    frame = model.getFrameId("tool")
    for q in robot.random_q(100, rng):
        qd, qdd = rng.normal(size=robot.n), rng.normal(size=robot.n)
        x = _configuration(model, q)
        pin.framesForwardKinematics(model, data, x)
        assert _relative(robot.fkine(q), data.oMf[frame].homogeneous) < PINOCCHIO_RTOL
        M = pin.crba(model, data, x)
        assert _relative(robot.inertia(q), np.triu(M) + np.triu(M, 1).T) < PINOCCHIO_RTOL
        assert _relative(robot.rne(q, qd, qdd), pin.rnea(model, data, x, qd, qdd)) < PINOCCHIO_RTOL


def test_to_urdf_says_what_urdf_cannot_hold():
    text = Robot("kr16").to_urdf()
    for missing in ("rotor inertia", "Coulomb friction", "acceleration limits", "axis signs"):
        assert missing in text


def test_to_urdf_imports_back_to_the_same_arm(tmp_path, rng):
    """kr16 -> URDF -> import-urdf: the description's chain gives the shipped pose."""
    urdf = tmp_path / "kr16.urdf"
    urdf.write_text(Robot("kr16").to_urdf())
    output = tmp_path / "back.toml"
    assert cli(["import-urdf", str(urdf), "--output", str(output)]) == 0
    description = load(output)
    assert description.convention == "chain" and description.n == 6
    model = RobotModel.from_metadata(_metadata(description))
    from kr16_models.reference.kinematics import fkine

    shipped = Robot("kr16")
    for q in shipped.random_q(20, rng):
        np.testing.assert_allclose(fkine(model, q), shipped.fkine(q), rtol=0, atol=1e-12)


def _metadata(description):
    from kr16_models.generator.models import Models

    return Models(description).metadata()


@pytest.mark.parametrize("name", DYNAMIC_ARMS)
def test_chain_form_kernels_agree_with_the_numpy_reference_and_the_bridge(built, name, rng):
    """The numpy reference and the Pinocchio bridge read the chain form from the metadata."""
    from kr16_models.interop.pinocchio import TOOL_FRAME, build_pinocchio_model
    from kr16_models.reference import dynamics, kinematics

    robot = built[name]
    model = build_pinocchio_model(robot.model)
    data = model.createData()
    for q in robot.random_q(50, rng):
        qd, qdd = rng.normal(size=robot.n), rng.normal(size=robot.n)
        x = _configuration(model, q)
        np.testing.assert_allclose(robot.fkine(q), kinematics.fkine(robot.model, q), rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(robot.jacob0(q), kinematics.jacob0(robot.model, q), rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(robot.rne(q, qd, qdd), dynamics.rne(robot.model, q, qd, qdd),
                                   rtol=0, atol=1e-10)
        pin.framesForwardKinematics(model, data, x)
        frame = model.getFrameId(TOOL_FRAME)
        assert _relative(robot.fkine(q), data.oMf[frame].homogeneous) < PINOCCHIO_RTOL
        assert _relative(robot.rne(q, qd, qdd) - robot.friction_torque(qd),
                         pin.rnea(model, data, x, qd, qdd)) < PINOCCHIO_RTOL


def test_chain_form_document_and_repr(generated, built):
    tex = (generated / "arm7_urdf" / "equations.tex").read_text()
    assert "\\section{Joint chain}" in tex and "DH table" not in tex
    assert "joint chain" in repr(built["arm7_urdf"])


# The import itself ----------------------------------------------------------------------------
def test_import_maps_limits_friction_and_names(imported):
    kr16 = load(imported["kr16_urdf"])
    shipped = load("kr16")
    for mine, theirs in zip(kr16.joints, shipped.joints):
        assert mine.q_min == pytest.approx(theirs.q_min, abs=1e-12)
        assert mine.q_max == pytest.approx(theirs.q_max, abs=1e-12)
        assert mine.max_speed == pytest.approx(theirs.max_speed, abs=1e-12)
        assert mine.max_accel is None  # URDF has none
    for mine, theirs in zip(kr16.links, shipped.links):
        assert (mine.Fc_pos, mine.Fc_neg, mine.Fv, mine.Ia) == (theirs.Fc_pos, theirs.Fc_neg,
                                                                 theirs.Fv, 0.0)
    arm7 = load(imported["arm7_urdf"])
    assert arm7.name == "arm7_urdf" and arm7.joints[6].q_min is None  # continuous: endless
    assert all(j.name.isidentifier() for j in arm7.joints)
    text = import_urdf(DATA / "arm7.urdf")
    assert 'name = "arm7_iiwa_like"' in text  # "arm7 (iiwa-like)" as an identifier


def test_fixed_links_are_merged_as_pinocchio_merges_them(imported):
    """Link inertias of the import (fixed links merged, URDF inertial frames converted) equal
    Pinocchio's body inertias, which it keeps in the same joint frames."""
    for name in DYNAMIC_ARMS:
        urdf, _ = ARMS[name]
        description = load(imported[name])
        model, _ = _pinocchio(DATA / urdf)
        for j, link in enumerate(description.links, start=1):
            inertia = model.inertias[j]
            c, m = inertia.lever, inertia.mass
            J = inertia.inertia + m * ((c @ c) * np.eye(3) - np.outer(c, c))
            expected = [J[0, 0], J[0, 1], J[0, 2], J[1, 1], J[1, 2], J[2, 2], *(m * c), m]
            mine = [getattr(link, key) for key in ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX",
                                                   "MY", "MZ", "M")]
            np.testing.assert_allclose(mine, expected, rtol=0, atol=1e-12)


def test_urdf_without_inertials_is_kinematics_only(tmp_path):
    text = (DATA / "kr16_2.urdf").read_text()
    start = text.index("<inertial>")
    while "<inertial>" in text:
        start = text.index("<inertial>")
        text = text[:start] + text[text.index("</inertial>") + len("</inertial>"):]
    urdf = tmp_path / "bare.urdf"
    urdf.write_text(text)
    output = tmp_path / "bare.toml"
    assert cli(["import-urdf", str(urdf), "--output", str(output)]) == 0
    description = load(output)
    assert all(getattr(link, key) == 0 for link in description.links
               for key in ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "M"))
    assert "kinematics only" in output.read_text()


def _joint(name, kind, parent, child, extra=""):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/>{extra}</joint>')


LIMIT = '<axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/>'
LINKS = '<link name="a"/><link name="b"/><link name="c"/>'

#: Malformed or unsupported URDF: (text, what the one-line error names).
BAD = {
    "no parent": (f'<robot name="r">{LINKS}<joint name="j1" type="revolute"><child link="b"/>'
                  f'{LIMIT}</joint></robot>', "<joint name='j1'>: missing <parent"),
    "no child": (f'<robot name="r">{LINKS}<joint name="j1" type="revolute"><parent link="a"/>'
                 f'{LIMIT}</joint></robot>', "<joint name='j1'>: missing <child"),
    "unknown link": (f'<robot name="r">{LINKS}' + _joint("j1", "revolute", "a", "z", LIMIT)
                     + "</robot>", "<joint name='j1'> <child link='z'>: no such <link>"),
    "loop": (f'<robot name="r">{LINKS}' + _joint("j1", "revolute", "a", "b", LIMIT)
             + _joint("j2", "revolute", "b", "c", LIMIT) + _joint("j3", "revolute", "c", "a", LIMIT)
             + "</robot>", "loop"),
    "unknown type": (f'<robot name="r">{LINKS}' + _joint("j1", "hinge", "a", "b", LIMIT)
                     + "</robot>", "<joint name='j1'>: unknown joint type 'hinge'"),
    "zero axis": (f'<robot name="r">{LINKS}' + _joint(
        "j1", "revolute", "a", "b", '<axis xyz="0 0 0"/><limit lower="-1" upper="1"/>')
        + "</robot>", "<joint name='j1'> <axis>: the axis is the zero vector"),
    "nan": (f'<robot name="r">{LINKS}' + _joint(
        "j1", "revolute", "a", "b", f'<origin xyz="0 nan 0"/>{LIMIT}') + "</robot>",
        "<joint name='j1'> <origin> xyz: not a finite number: 'nan'"),
    "inf": (f'<robot name="r">{LINKS}' + _joint(
        "j1", "revolute", "a", "b", '<axis xyz="0 0 1"/><limit lower="-inf" upper="1"/>')
        + "</robot>", "<joint name='j1'> <limit> lower: not a finite number: '-inf'"),
    "mimic": (f'<robot name="r">{LINKS}' + _joint("j1", "revolute", "a", "b", LIMIT)
              + _joint("j2", "revolute", "b", "c", LIMIT + '<mimic joint="j1"/>') + "</robot>",
              "<joint name='j2'>: mimic joints are not supported"),
    "floating": (f'<robot name="r">{LINKS}' + _joint("j1", "floating", "a", "b") + "</robot>",
                 "<joint name='j1'>: floating joints are not supported"),
    "planar": (f'<robot name="r">{LINKS}' + _joint("j1", "planar", "a", "b") + "</robot>",
               "<joint name='j1'>: planar joints are not supported"),
    "xacro": ('<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="r">'
              '<xacro:macro name="m"/></robot>', "is xacro, not URDF"),
    "not xml": ("<robot", "is not valid XML"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_malformed_urdf_gets_one_line_naming_the_element_and_writes_nothing(case, tmp_path,
                                                                            capsys):
    text, named = BAD[case]
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(text)
    with pytest.raises(URDFError) as error:
        import_urdf(urdf)
    message = str(error.value)
    assert "\n" not in message and named in message and str(urdf) in message
    output = tmp_path / "out.toml"
    assert cli(["import-urdf", str(urdf), "--output", str(output)]) == 2
    assert not output.exists() and list(tmp_path.iterdir()) == [urdf]
    assert named in capsys.readouterr().err


#: A chain-form joint table with one field replaced: (field, value, what the error says).
CHAIN_JOINT = {"name": '"j1"', "type": '"revolute"', "xyz": "[0.0, 0.0, 0.5]",
               "rpy": '[0.0, "pi/2", 0.0]', "axis": "[0.0, 0.0, 1.0]", "range_deg": "[-90.0, 90.0]"}
BAD_CHAIN = [("axis", "[0.0, 0.0, 0.0]", "joints[0].axis: must not be the zero vector"),
             ("axis", "[0.0, 1.0]", "joints[0].axis: must be a list of 3"),
             ("rpy", '["pi/2", "half", 0.0]', "joints[0].rpy[1]: must be a number"),
             ("type", '"planar"', "joints[0].type: must be one of revolute, continuous, prismatic"),
             ("sign", "1", "joints[0].sign: unknown field")]


@pytest.mark.parametrize("field, value, message", BAD_CHAIN)
def test_chain_form_errors_name_the_field(tmp_path, field, value, message):
    from kr16_models.generator.description import DescriptionError

    joint = dict(CHAIN_JOINT, **{field: value})
    lines = ['name = "bad"', 'title = "bad"', 'convention = "chain"', "gravity = [0.0, 0.0, -9.81]",
             "[[joints]]"] + [f"{key} = {text}" for key, text in joint.items()]
    lines += ["[[links]]"] + [f"{key} = 0.0" for key in ("XX", "XY", "XZ", "YY", "YZ", "ZZ",
                                                         "MX", "MY", "MZ", "M", "Ia", "Fc", "Fv")]
    lines.append("gear_ratio = 1.0")
    path = tmp_path / "bad.toml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DescriptionError, match=re.escape(message)):
        load(path)


def test_chain_form_reads_a_continuous_joint_and_a_skew_axis(tmp_path):
    joint = dict(CHAIN_JOINT, type='"continuous"', axis="[0.0, 3.0, 4.0]")
    del joint["range_deg"]
    lines = ['name = "ok"', 'title = "ok"', 'convention = "chain"', "gravity = [0.0, 0.0, -9.81]",
             "[[joints]]"] + [f"{key} = {text}" for key, text in joint.items()]
    lines += ["[[links]]"] + [f"{key} = 0.0" for key in ("XX", "XY", "XZ", "YY", "YZ", "ZZ",
                                                         "MX", "MY", "MZ", "M", "Ia", "Fc", "Fv")]
    lines.append("gear_ratio = 1.0")
    path = tmp_path / "ok.toml"
    path.write_text("\n".join(lines) + "\n")
    (joint,) = load(path).joints
    assert joint.type == "revolute" and joint.q_min is None and joint.max_speed is None
    assert joint.axis == pytest.approx((0.0, 0.6, 0.8), abs=1e-15)
    assert joint.origin.rpy == pytest.approx((0.0, np.pi / 2, 0.0), abs=1e-15)


def test_tip_not_below_base_is_refused(tmp_path):
    with pytest.raises(URDFError, match="--tip: link 'base' is not below the base link 'link_3'"):
        import_urdf(DATA / "kr16_2.urdf", base="link_3", tip="base")
    with pytest.raises(URDFError, match="--base: no <link name='nowhere'>"):
        import_urdf(DATA / "kr16_2.urdf", base="nowhere")


def test_robot_name_that_cannot_name_a_module_is_refused():
    with pytest.raises(URDFError, match="--name: the robot name 'checks' is taken"):
        import_urdf(DATA / "kr16_2.urdf", name="checks")


def test_moving_joint_off_the_chain_is_refused():
    """A chain to link_3 leaves joints a4..a6 below it: they cannot be folded."""
    with pytest.raises(URDFError, match="<joint name='joint_a4'>: revolute joint off the chain"):
        import_urdf(DATA / "kr16_2.urdf", tip="link_3")
