"""The KR16 study end to end (``kr16-models study``): trajectories, kinematics, manipulability,
dynamics, workspace and control, each figure of the study's chapter III and a short report.

:func:`run_study` writes PNG figures, two GIF animations and ``report.md`` (numbers in tables)
into a folder; docs/study.md maps each file to the study's figure. ``quick=True`` uses coarse
grids and short simulations (for tests); the default sizes take well under a minute.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import analysis, control, plots, thesis, trajectory, validation, workspace
from .model import PARAMETER_NAMES
from .progress import SILENT, Progress
from .robot import Robot
from .simulation import simulate

#: Working volume of the wrist point given by the manufacturer (m^3) and where it is stated.
DATA_SHEET_VOLUME = {
    "kr16_arc_hw": (15.44, "KR 16 arc HW data sheet, as quoted in the study (section II.5.2) and KR16.md"),
}

#: The study's poses, KUKA axis angles in degrees.
POSES = {
    "zero": (0, 0, 0, 0, 0, 0),            # arm stretched forward, horizontal (KUKA zero)
    "home": (0, -90, 90, 0, 0, 0),         # mastering/home pose: wrist singular (A5 = 0)
    "work": (20, -60, 100, 30, 45, -20),   # a general pose away from singularities
    "start": (-30, -80, 100, 20, 50, -10),  # start and end of the control task
    "end": (40, -50, 70, -30, 70, 30),
}


@dataclass
class StudyResult:
    """What :func:`run_study` produced: the files written and the key numbers of the report."""

    folder: Path
    files: list = field(default_factory=list)
    numbers: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)


def _pose(robot, name) -> np.ndarray:
    """A study pose, clipped into the robot's limits (the poses are written for the KR16)."""
    q = np.radians(np.array(POSES[name], dtype=float))
    return np.clip(q, np.where(np.isfinite(robot.q_min), robot.q_min, -np.inf),
                   np.where(np.isfinite(robot.q_max), robot.q_max, np.inf))


def _table(header, rows) -> list:
    """Markdown table lines; floats with 4 significant digits."""
    def cell(value):
        if isinstance(value, (float, np.floating)):
            return "-" if np.isnan(value) else f"{value:.4g}"
        return str(value)

    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return lines + [""]


def _frictionless(robot) -> Robot:
    """A copy of the robot without friction (the study's forward-dynamics demonstration)."""
    other = copy.copy(robot)
    p = robot.parameters
    p[:, PARAMETER_NAMES.index("Fc_pos"):] = 0.0  # Fc_pos, Fc_neg, Fv
    other.parameters = p
    return other


def run_study(robot_name="kr16", folder=None, quick=False,
              progress: Progress = SILENT) -> StudyResult:
    """Run every part of the study for one robot and write its figures and report.

    Parameters
    ----------
    robot_name : str
        A compiled robot (``"kr16"``, ``"kr16_arc_hw"``, ...).
    folder : str or Path, optional
        Output folder (created), ``./study-<robot>`` by default.
    quick : bool
        Coarse grids and short simulations (a few seconds, for tests).
    progress : Progress, optional
        Reports each section as it starts and ends, and bars over the long loops (the
        animations, the controlled runs); silent by default.

    Returns
    -------
    StudyResult

    Raises
    ------
    ImportError
        If matplotlib (the ``plot`` extra) is missing: checked before anything is computed or
        any folder made.
    """
    plots.require_matplotlib()
    robot_name = validation.text(robot_name, "robot_name")
    folder = Path(f"study-{robot_name}") if folder is None else validation.path(folder, "folder")
    quick = validation.flag(quick, "quick")
    validation.instance(progress, "progress", Progress)
    robot = Robot(robot_name)
    made = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    try:
        return _run(robot, robot_name, folder, quick, progress)
    except BaseException:
        if made and not any(folder.iterdir()):  # leave no empty folder behind
            folder.rmdir()
        raise


def _run(robot, robot_name, folder, quick, progress) -> StudyResult:
    """The body of :func:`run_study`, into an existing folder."""
    result = StudyResult(folder)
    report = [f"# Study of the {robot.model.title} (`{robot_name}`)", "",
              "Figures and numbers of the study's chapter III (see docs/study.md for the mapping). "
              "Dynamic parameters are the project's documented estimates.", ""]
    started = time.perf_counter()

    def figure(fig, name):
        result.files.append(plots.save(fig, folder / name))

    def section(title):
        progress.begin(title)
        report.extend([f"## {title}", ""])

    def done(title):
        result.timings[title] = progress.end(title)

    names = list(robot.model.joint_names)
    q_zero, q_home, q_work = _pose(robot, "zero"), _pose(robot, "home"), _pose(robot, "work")
    q_start, q_end = _pose(robot, "start"), _pose(robot, "end")

    # III.4 - III.5: joint-space trajectories -------------------------------------------------
    section("Trajectories")
    t = np.arange(0.0, 2.0 + 1e-9, 0.056)  # the study: 2 s, 56 ms samples
    jt = trajectory.jtraj(q_zero, q_home, t)
    figure(plots.plot_joints(jt.t, jt.q, names=names, title="jtraj zero -> home: q (III.2)"), "fig_III2_jtraj_q.png")
    figure(plots.plot_joints(jt.t, qd=jt.qd, qdd=jt.qdd, joints=[1, 2], names=names,
                             title="jtraj: qd and qdd of A2, A3 (III.3)"), "fig_III3_jtraj_qd_qdd.png")
    figure(plots.plot_tool_path(robot, jt.t, jt.q, title="Tool position along the jtraj (III.4, III.5)"),
           "fig_III4_III5_tool_path.png")
    trap = trajectory.trapezoidal(q_start, q_end, robot.qd_max, robot.qdd_max, dt=0.004)
    figure(plots.plot_joints(trap.t, trap.q, trap.qd, trap.qdd, names=names,
                             title="Synchronised trapezoidal profile at the joint limits"), "trapezoidal_sync.png")
    via = np.array([q_home, q_work, q_start, q_end])
    vt = trajectory.jtraj_via(via, robot.qd_max, robot.qdd_max, dt=0.004)
    figure(plots.plot_joints(vt.t, vt.q, vt.qd, names=names, title="Through via points home, work, start, end"),
           "via_points.png")
    passes = [np.min(np.max(np.abs(vt.q - point), axis=1)) for point in via]
    report += _table(["trajectory", "duration (s)", "max abs(qd)/qd_max", "max abs(qdd)/qdd_max", "check"], [
        ["jtraj zero -> home", jt.duration, np.max(np.abs(jt.qd) / robot.qd_max),
         np.max(np.abs(jt.qdd) / robot.qdd_max),
         f"end points exact: {np.allclose(jt.q[[0, -1]], [q_zero, q_home])}, qd = qdd = 0 at ends"],
        ["trapezoid start -> end", trap.duration, np.max(np.abs(trap.qd) / robot.qd_max),
         np.max(np.abs(trap.qdd) / robot.qdd_max), "all joints arrive together at the limit of the leading one"],
        ["via points (4)", vt.duration, np.max(np.abs(vt.qd) / robot.qd_max), np.max(np.abs(vt.qdd) / robot.qdd_max),
         f"passes every via point within {max(passes):.1e} rad"]])
    result.numbers.update(trapezoid_duration=trap.duration, via_duration=vt.duration)
    done("Trajectories")

    # III.6 - III.9: the arm in 3-D -----------------------------------------------------------
    section("Graphics")
    figure(plots.plot_robot(robot, q_work, title=f"{robot.model.title}: frames and floor shadow (III.6)"),
           "fig_III6_robot.png")
    twin = copy.copy(robot)
    base = np.eye(4)
    base[:3, :3] = [[-1, 0, 0], [0, -1, 0], [0, 0, 1]]  # facing the first robot
    base[:3, 3] = [2.5, 0.8, 0.0]
    twin.base = base
    labels = [f"{robot_name}, base at origin", f"{robot_name}, base at (2.5, 0.8, 0) turned 180 deg"]
    figure(plots.plot_scene([robot, twin], [q_work, q_home], labels=labels,
                            title="Two robots with different base placements (III.7)"), "fig_III7_two_robots.png")
    figure(plots.plot_views(robot, q_work, title="Several views of the same robot (III.8)"), "fig_III8_views.png")
    teach_figure, _sliders = plots.teach(robot, q_work)
    figure(teach_figure, "fig_III9_teach.png")
    result.files.append(plots.animate(robot, jt.q, folder / "jtraj_animation.gif",
                                      max_frames=12 if quick else 36, title="jtraj zero -> home",
                                      t=jt.t, progress=progress))
    report += ["Stick figures follow the DH displacements (column, shoulder offset, links); the x mark is "
               "the wrist point. `plots.teach` opens the slider window interactively; here it is saved "
               "as a still.", ""]
    done("Graphics")

    # III.10 - III.11: Cartesian straight line -----------------------------------------------
    section("Cartesian straight line")
    T0, T1 = robot.fkine(q_start), robot.fkine(q_end)
    line_t = np.linspace(0.0, 2.0, 51 if quick else 201)
    clock = time.perf_counter()
    path = trajectory.ctraj_joints(robot, T0, T1, line_t, q_start)
    per_point = (time.perf_counter() - clock) / line_t.size
    reached = robot.fkine(path.q)
    deviation = np.max(np.linalg.norm(reached[:, :3, 3] - path.T[:, :3, 3], axis=1))
    figure(plots.plot_joints(path.t, path.q, path.qd, names=names,
                             title="Straight tool line start -> end, joints (III.11)"), "fig_III11_cartesian_line.png")
    figure(plots.plot_tool_path(robot, path.t, path.q, title="Straight tool line: tool position"),
           "cartesian_line_tool.png")
    # A line through the wrist singularity: A5 changes sign while A1..A3 stay put, so the tool
    # turns about an axis that A4 and A6 can only follow by flipping around.
    q_a, q_b = q_work.copy(), q_work.copy()
    q_a[3:] = np.radians([30, 25, 0])
    q_b[3:] = np.radians([30, -25, 0])
    singular_path = trajectory.ctraj_joints(robot, robot.fkine(q_a), robot.fkine(q_b), line_t, q_a)
    figure(plots.plot_measures(singular_path.t, {names[j]: singular_path.speed_ratio[:, j] for j in range(robot.n)},
                               title="Line through the wrist singularity: abs(qd) / qd_max", ylabel="speed ratio",
                               log=True), "cartesian_line_singular.png")
    report += _table(["line", "samples", "IK time per point (ms)", "max deviation from the line (m)", "events"], [
        ["start -> end", line_t.size, 1e3 * per_point, deviation, "; ".join(path.report()) or "none"],
        ["through the wrist singularity", line_t.size, "", np.max(np.linalg.norm(
            robot.fkine(singular_path.q)[:, :3, 3] - singular_path.T[:, :3, 3], axis=1)),
         "; ".join(singular_path.report()) or "none"]])
    result.numbers.update(line_events=len(path.events), singular_line_events=len(singular_path.events))
    done("Cartesian straight line")

    # III.8: Jacobian, manipulability, singularities ------------------------------------------
    section("Jacobian and manipulability")
    q_elbow = q_work.copy()
    dh = robot.dh_table()
    if robot.model.convention == "standard":
        # Stretched elbow from the DH table: theta3 = atan2(d4, a3), theta3 = offset + sign A3.
        q_elbow[2] = (np.arctan2(dh["d"][3], dh["a"][2]) - dh["theta"][2]) / dh["sign"][2]
    poses = {"zero": q_zero, "home": q_home, "work": q_work, "elbow stretched": q_elbow}
    rows, sigmas = [], []
    for label, q in poses.items():
        sigma = analysis.singular_values(robot, q)
        sigmas.append(sigma)
        rows.append([label, analysis.manipulability(robot, q), analysis.manipulability(robot, q, "asada", "trans"),
                     analysis.manipulability(robot, q, "dynamic"), analysis.condition_number(robot, q),
                     ", ".join(analysis.singularities(robot, q)) or "-"])
    report += _table(["pose", "Yoshikawa", "Asada (trans)", "dynamic", "cond(J0)", "singularities"], rows)
    figure(plots.plot_singular_values(list(poses), sigmas, title="Singular values of J0"), "singular_values.png")
    # Along the line through the wrist singularity: the measures dip where it is crossed. (The
    # jtraj zero -> home keeps A5 = 0, so it is wrist-singular from end to end.)
    figure(plots.plot_manipulability(singular_path.t, singular_path.q, robot,
                                     title="Measures along the line through the wrist singularity"),
           "manipulability.png")
    report += [f"Along the jtraj zero -> home A5 stays 0: Yoshikawa's measure is "
               f"{np.max(analysis.manipulability(robot, jt.q)):.1e} at most (wrist-singular throughout).", ""]
    load = np.array([0, 0, -16 * 9.81, 0, 0, 0])  # the rated payload's weight, held at the tool
    push = np.array([100.0, 0, 0, 0, 0, 0])
    report += ["Static torques tau = J0^T F (N m) at the work pose:", ""]
    report += _table(["wrench"] + names, [
        ["16 kg weight (F_z = -157 N)"] + list(analysis.static_torques(robot, q_work, load)),
        ["100 N push along x"] + list(analysis.static_torques(robot, q_work, push))])
    result.numbers["manipulability_home"] = float(analysis.manipulability(robot, q_home))
    done("Jacobian and manipulability")

    # III.9: inverse dynamics -----------------------------------------------------------------
    section("Inverse dynamics")
    tau = robot.rne(jt.q, jt.qd, jt.qdd)
    figure(plots.plot_joints(jt.t, tau=tau, joints=[0, 1, 2], names=names,
                             title="Joint torques along the jtraj (III.12)"), "fig_III12_torques.png")
    share = analysis.gravity_share(robot, jt.q, jt.qd, jt.qdd)
    figure(plots.plot_gravity_share(jt.t, share, names=names, title="Gravity torque and its share (III.13, III.14)"),
           "fig_III13_III14_gravity.png")
    q_grid_2 = np.linspace(robot.q_min[1], robot.q_max[1], 16 if quick else 61)
    q_grid_3 = np.linspace(robot.q_min[2], robot.q_max[2], 16 if quick else 61)
    grid = np.zeros((q_grid_2.size * q_grid_3.size, robot.n))
    grid[:, 1], grid[:, 2] = (g.ravel() for g in np.meshgrid(q_grid_2, q_grid_3, indexing="ij"))
    m11_grid = analysis.joint_inertia(robot, grid).reshape(q_grid_2.size, q_grid_3.size)
    m11 = analysis.joint_inertia(robot, jt.q)
    figure(plots.plot_inertia(jt.t, m11, q_grid_2, q_grid_3, m11_grid, title="Inertia seen by axis 1 (III.15)"),
           "fig_III15_inertia.png")
    report += ["rne at the zero pose, qd = 5 rad/s, qdd = 1 rad/s^2 (the study's example), N m: "
               + ", ".join(f"{v:.1f}" for v in robot.rne(q_zero, np.full(robot.n, 5.0), np.ones(robot.n))), ""]
    report += _table(["joint", "peak abs(tau) (N m)", "peak abs(Q) (N m)", "rms(Q)/rms(tau)"],
                     [[names[j], np.max(np.abs(share.tau[:, j])), np.max(np.abs(share.gravity[:, j])),
                       share.rms_share[j]] for j in range(robot.n)])
    report += _table(["M_11 (kg m^2)", "min", "max", "max/min"], [
        ["along the jtraj", m11.min(), m11.max(), m11.max() / m11.min()],
        ["over the (A2, A3) grid", m11_grid.min(), m11_grid.max(), m11_grid.max() / m11_grid.min()]])
    result.numbers.update(gravity_rms_share_A2=float(share.rms_share[1]),
                          m11_ratio=float(m11_grid.max() / m11_grid.min()))
    done("Inverse dynamics")

    # III.10: forward dynamics, the arm falling from the zero pose -----------------------------
    section("Forward dynamics")
    free = _frictionless(robot)
    fall_t = np.linspace(0.0, 1.0, 251 if quick else 1001)
    fall = simulate(free, q_zero, np.zeros(robot.n), fall_t)
    energy = free.energy(fall.q, fall.qd).sum(axis=1)
    figure(plots.plot_joints(fall.t, fall.q, fall.qd, names=names,
                             title="Released at rest from the zero pose, zero torque, no friction (III.16)"),
           "fig_III16_free_fall.png")
    result.files.append(plots.animate(free, fall.q, folder / "fig_III17_free_fall.gif",
                                      max_frames=12 if quick else 36, title="Falling under gravity (III.17)",
                                      t=fall.t, progress=progress))
    report += _table(["quantity", "value"], [
        ["RK4 step (ms)", 1e3 * (fall_t[1] - fall_t[0])],
        ["final A2, A3 (deg)", ", ".join(f"{v:.1f}" for v in np.degrees(fall.q[-1, 1:3]))],
        ["largest abs(A1) reached (deg)", np.degrees(np.max(np.abs(fall.q[:, 0])))],
        ["energy drift (J)", np.max(np.abs(energy - energy[0]))],
        ["joints past their limits (no stops in the model)",
         ", ".join(names[j] for j in range(robot.n)
                   if np.any((fall.q[:, j] < robot.q_min[j]) | (fall.q[:, j] > robot.q_max[j]))) or "none"]])
    first_moments = free.parameters[1:3, 8]  # MZ of links 2 and 3: mass off the arm plane
    report += [f"No torque acts on A1, yet it turns by up to {np.degrees(np.max(np.abs(fall.q[:, 0]))):.1f} deg: "
               "the falling upper arm and forearm exert Coriolis and centrifugal torques on axis 1 (the "
               "study's III.17 observation). That coupling needs link mass off the arm plane, which the "
               f"estimated parameters have (first moments MZ of links 2, 3: {first_moments[0]:.2f}, "
               f"{first_moments[1]:.2f} kg m, the motor housings).", ""]
    result.numbers["energy_drift"] = float(np.max(np.abs(energy - energy[0])))
    done("Forward dynamics")

    # Workspace -------------------------------------------------------------------------------
    section("Workspace")
    cloud = workspace.wrist_cloud(robot, np.radians(15.0 if quick else 5.0))
    cell = 0.02 if quick else 0.005
    arm = workspace.arm_section(robot, cell)
    top = workspace.top_section(robot, arm)
    volume = workspace.working_volume(robot, section=arm)
    bound = workspace.reach_bound(robot)
    rho = np.hypot(cloud[:, 0], cloud[:, 1])
    figure(plots.plot_workspace(cloud, arm, top, title=f"{robot.model.title}: envelope of the wrist point (II.4)"),
           "workspace.png")
    sheet = DATA_SHEET_VOLUME.get(robot_name)
    report += _table(["quantity", "value"], [
        ["wrist points sampled (A1..A3 grid)", len(cloud)],
        ["largest distance from axis 1 (m)", rho.max()],
        ["reach bound a1 + sqrt((a2 + l3)^2 + c^2) (m)", bound],
        ["height range of the wrist point (m)", f"{cloud[:, 2].min():.3f} .. {cloud[:, 2].max():.3f}"],
        [f"volume, {1e3 * volume.cell:.0f} mm cells (m^3)", volume.volume],
        [f"volume, {2e3 * volume.cell:.0f} mm cells (m^3)", volume.coarse],
        ["error estimate abs(V_h - V_2h) (m^3)", volume.error],
        ["Richardson extrapolation 2 V_h - V_2h (m^3)", volume.extrapolated],
        ["data sheet (m^3)", f"{sheet[0]} ({sheet[1]})" if sheet else "no data-sheet figure found"],
        ["difference, extrapolated vs data sheet",
         f"{100 * (volume.extrapolated / sheet[0] - 1):+.1f} %" if sheet else "-"]])
    result.numbers.update(volume=volume.volume, volume_error=volume.error,
                          volume_extrapolated=volume.extrapolated, reach=float(rho.max()), reach_bound=bound)
    done("Workspace")

    # Control ---------------------------------------------------------------------------------
    section("Control")
    duration = 1.0 if quick else 2.0
    sim_t = np.arange(0.0, duration + 0.5 + 1e-9, 0.004 if quick else 0.002)
    plant_payload = robot.with_payload(16.0, [0.0, 0.08, 0.12])
    joint_ref = control.JointReference(robot, q_start, q_end, duration)
    line_ref = control.LineReference(T0, T1, duration)
    laws = [("computed torque", lambda: control.ComputedTorque(robot, joint_ref), joint_ref),
            ("PD + gravity", lambda: control.PDGravity(robot, joint_ref), joint_ref),
            ("operational space (RPY)", lambda: control.OperationalSpace(robot, joint_ref), joint_ref),
            ("resolved rate (DLS)", lambda: control.ResolvedRate(robot, joint_ref), joint_ref),
            ("operational space, line", lambda: control.OperationalSpace(robot, line_ref), line_ref),
            ("resolved rate, line", lambda: control.ResolvedRate(robot, line_ref), line_ref)]
    rows = []
    for plant, label in ((robot, "exact model"), (plant_payload, "16 kg payload not in the model")):
        runs = [control.track(plant, make(), ref, sim_t, q_start, name=name)
                for name, make, ref in progress.iterate(laws, f"controlled runs, {label}")]
        figure(plots.plot_tracking(runs, title=f"Tracking errors, {label}"),
               "control_tracking.png" if plant is robot else "control_tracking_payload.png")
        for run in runs:
            s = run.summary()
            rows.append([run.name, label, s["max position error (mm)"], s["final position error (mm)"],
                         s["max orientation error (deg)"], s.get("max joint error (deg)", "-")])
            result.numbers[f"{run.name} | {label}"] = s["max position error (mm)"]
    report += [f"Task: {duration:g} s quintic from the start to the end pose (joint space; the line laws follow "
               "the straight tool line between the same poses), then 0.5 s holding. Gains: omega = 20 rad/s, "
               "zeta = 1 for every law (resolved rate: K = 10 /s, K_v = 40 /s, the same characteristic "
               "polynomial). The payload is the rated 16 kg at (0, 80, 120) mm in the tool frame.", ""]
    report += _table(["law", "plant", "max position error (mm)", "final position error (mm)",
                      "max orientation error (deg)", "max joint error (deg)"], rows)
    report += ["With the exact model, computed torque and operational-space control track to the "
               "integration error; PD + gravity and resolved rate lag while moving (no inertial "
               "feedforward). The unmodelled payload's weight leaves every law a steady offset of about "
               "M^-1 dQ / omega^2 (no integral action): the gains scale with the model's inertia, and "
               "16 kg at the flange is heavy next to the wrist links, so the wrist yields most.", ""]
    done("Control")

    if robot_name == thesis.STUDY_ROBOT:  # the study's own model: chapter III's printed numbers beside it
        comparison = thesis.report_lines()
        print("\n".join(comparison))
        report += comparison

    total = time.perf_counter() - started
    report += ["## Timing", ""]
    report += _table(["part", "time (s)"], [[k, v] for k, v in result.timings.items()] + [["total", total]])
    result.timings["total"] = total
    (folder / "report.md").write_text("\n".join(report))
    result.files.append(str(folder / "report.md"))
    return result
