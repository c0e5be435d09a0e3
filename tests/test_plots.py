"""Every figure renders headless and is saved as a valid, non-trivial PNG or GIF."""

import copy
import re

import numpy as np
import pytest

import matplotlib  # noqa: F401  (the test extra has it: a missing one fails, never skips)

from kr16_models import KR16
from kr16_models import analysis, control, plots, workspace
from kr16_models.trajectory import jtraj

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GIF_MAGICS = (b"GIF87a", b"GIF89a")
#: A rendered figure with axes, lines and labels is tens of kB; an empty canvas is a few kB.
MIN_BYTES = 10_000
POSE = np.radians([20, -60, 100, 30, 45, -20])


@pytest.fixture(scope="module")
def kr16():
    return KR16()


@pytest.fixture(scope="module")
def motion():
    return jtraj(np.zeros(6), np.radians([0, -90, 90, 0, 0, 0]), np.linspace(0, 2, 30))


def check_png(path):
    data = open(path, "rb").read()
    assert data[:8] == PNG_MAGIC, path
    assert len(data) > MIN_BYTES, (path, len(data))


@pytest.fixture
def headless(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.delenv("MPLBACKEND", raising=False)


def test_backend_is_agg_without_a_display(headless, kr16, motion, tmp_path):
    import matplotlib

    check_png(plots.save(plots.plot_joints(motion.t, motion.q, motion.qd, motion.qdd), tmp_path / "joints.png"))
    assert matplotlib.get_backend().lower() == "agg"


def test_time_and_tool_figures(headless, kr16, motion, tmp_path):
    tau = kr16.rne(motion.q, motion.qd, motion.qdd)
    check_png(plots.save(plots.plot_joints(motion.t, tau=tau, joints=[0, 1, 2]), tmp_path / "tau.png"))
    check_png(plots.save(plots.plot_tool_path(kr16, motion.t, motion.q), tmp_path / "tool.png"))
    with pytest.raises(ValueError, match="at least one"):
        plots.plot_joints(motion.t)


def test_arm_figures(headless, kr16, tmp_path):
    check_png(plots.save(plots.plot_robot(kr16, POSE), tmp_path / "robot.png"))
    check_png(plots.save(plots.plot_views(kr16, POSE), tmp_path / "views.png"))
    twin = copy.copy(kr16)
    base = np.eye(4)
    base[:3, 3] = [2.0, 0.5, 0.0]
    twin.base = base
    check_png(plots.save(plots.plot_scene([kr16, twin], [POSE, np.zeros(6)]), tmp_path / "scene.png"))


def test_stick_figure_follows_the_kinematics(headless, kr16):
    plt = plots._pyplot()
    figure = plt.figure()
    ax = figure.add_subplot(projection="3d")
    stick = plots.StickFigure(ax, kr16, np.zeros(6), frames="all")
    stick.update(POSE)
    x, y, z = stick.links.get_data_3d()
    np.testing.assert_allclose([x[-1], y[-1], z[-1]], kr16.fkine(POSE)[:3, 3], atol=1e-12)
    np.testing.assert_allclose(stick.shadow.get_data_3d()[2], 0.0)  # on the floor
    assert len(stick.triads) == 8  # base, six DH frames, tool
    plt.close(figure)


def test_animation_is_a_gif(headless, kr16, motion, tmp_path):
    path = plots.animate(kr16, motion.q, tmp_path / "motion.gif", max_frames=6)
    data = open(path, "rb").read()
    assert data[:6] in GIF_MAGICS and len(data) > MIN_BYTES
    from PIL import Image

    with Image.open(path) as image:
        assert image.n_frames == 6


def test_teach_window_builds_and_moves(headless, kr16, tmp_path):
    figure, sliders = plots.teach(kr16, POSE)
    assert len(sliders) == 6
    sliders[0].set_val(45.0)
    assert sliders[0].val == 45.0
    check_png(plots.save(figure, tmp_path / "teach.png"))


def test_analysis_figures(headless, kr16, motion, tmp_path):
    cloud = workspace.wrist_cloud(kr16, np.radians(20))
    section = workspace.arm_section(kr16, 0.04)
    check_png(plots.save(plots.plot_workspace(cloud, section, workspace.top_section(kr16, section)),
                         tmp_path / "workspace.png"))
    check_png(plots.save(plots.plot_measures(motion.t, {"w": analysis.manipulability(kr16, motion.q) + 1e-3},
                                             log=True), tmp_path / "measures.png"))
    share = analysis.gravity_share(kr16, motion.q, motion.qd, motion.qdd)
    check_png(plots.save(plots.plot_gravity_share(motion.t, share), tmp_path / "gravity.png"))
    q2, q3 = np.linspace(-2, 0.5, 8), np.linspace(-2, 2.5, 9)
    grid = np.zeros((72, 6))
    grid[:, 1], grid[:, 2] = (g.ravel() for g in np.meshgrid(q2, q3, indexing="ij"))
    m11 = analysis.joint_inertia(kr16, grid).reshape(8, 9)
    check_png(plots.save(plots.plot_inertia(motion.t, analysis.joint_inertia(kr16, motion.q), q2, q3, m11),
                         tmp_path / "inertia.png"))
    sigma = analysis.singular_values(kr16, np.stack([POSE, np.zeros(6)]))
    check_png(plots.save(plots.plot_singular_values(["work", "zero"], sigma), tmp_path / "sigma.png"))


def test_tracking_figure(headless, kr16, tmp_path):
    ref = control.JointReference(kr16, POSE, POSE + 0.1, 0.2)
    run = control.track(kr16, control.ComputedTorque(kr16, ref), ref, np.arange(0, 0.2, 0.01), POSE)
    check_png(plots.save(plots.plot_tracking([run]), tmp_path / "tracking.png"))


# What the study's figures must show ------------------------------------------------------
def test_tool_path_is_drawn_in_3d_along_the_whole_motion(headless, kr16):
    """A straight line mostly along y (the study's start -> end line moves 1.28 m in y): the
    3-D path holds every tool position, so its extent is the motion's in x, y and z."""
    from kr16_models.trajectory import ctraj_joints

    q_start, q_end = np.radians([-30, -80, 100, 20, 50, -10]), np.radians([40, -50, 70, -30, 70, 30])
    path = ctraj_joints(kr16, kr16.fkine(q_start), kr16.fkine(q_end), np.linspace(0, 2, 41), q_start)
    figure = plots.plot_tool_path(kr16, path.t, path.q)
    space = [ax for ax in figure.axes if hasattr(ax, "zaxis")]
    assert len(space) == 1
    drawn = [line for line in space[0].get_lines() if line.get_label() == "tool path"][0]
    points = np.array(drawn.get_data_3d()).T
    np.testing.assert_allclose(points, kr16.fkine(path.q)[:, :3, 3], atol=1e-12)
    assert np.ptp(points[:, 1]) > 1.2  # the motion in y is drawn
    for axis, (low, high) in zip("xyz", (space[0].get_xlim(), space[0].get_ylim(), space[0].get_zlim())):
        assert low <= points[:, "xyz".index(axis)].min() and points[:, "xyz".index(axis)].max() <= high
    assert {space[0].get_xlabel(), space[0].get_ylabel(), space[0].get_zlabel()} == {"x (m)", "y (m)", "z (m)"}
    plots._pyplot().close(figure)


def test_gravity_share_stays_on_its_axis(headless, kr16, motion):
    share = analysis.gravity_share(kr16, motion.q, motion.qd, motion.qdd)
    figure = plots.plot_gravity_share(motion.t, share)
    ratio_axes = [ax for ax in figure.axes if ax.get_ylabel() == "gravity / total"]
    assert len(ratio_axes) == 3
    for ax, j in zip(ratio_axes, (0, 1, 2)):
        low, high = ax.get_ylim()
        for line in ax.get_lines():
            y = np.asarray(line.get_ydata(), dtype=float)
            assert np.all((y[np.isfinite(y)] >= low) & (y[np.isfinite(y)] <= high))
        beyond = np.sum((share.share[:, j] > plots.SHARE_RANGE[1]) | (share.share[:, j] < plots.SHARE_RANGE[0]))
        markers = sum(len(line.get_xdata()) for line in ax.get_lines() if line.get_marker() in ("^", "v"))
        assert markers == beyond
    assert any(np.any(np.abs(share.share[:, j]) > plots.SHARE_RANGE[1]) for j in range(3))
    plots._pyplot().close(figure)


def test_manipulability_panels_have_units(headless, kr16, motion):
    figure = plots.plot_manipulability(motion.t, motion.q, kr16)
    labels = [ax.get_ylabel() for ax in figure.axes]
    assert len(labels) == 3 and all(re.search(r"\(.+\)$", label) for label in labels)
    assert len(set(labels)) == 3  # one unit per panel
    yoshikawa = [line for ax in figure.axes for line in ax.get_lines() if line.get_label() == "Yoshikawa"][0]
    np.testing.assert_allclose(yoshikawa.get_ydata(), np.maximum(analysis.manipulability(kr16, motion.q), 1e-12))
    plots._pyplot().close(figure)


def test_singular_values_near_zero_are_marked(headless, kr16):
    sigma = analysis.singular_values(kr16, np.stack([POSE, np.zeros(6), np.radians([0, -90, 90, 0, 0, 0])]))
    small = sigma < plots.SINGULAR_FLOOR
    assert small.sum() >= 2  # zero and home are singular
    figure = plots.plot_singular_values(["work", "zero", "home"], sigma)
    ax = figure.axes[0]
    marked = sum(len(line.get_xdata()) for line in ax.get_lines() if line.get_marker() == "x")
    assert marked == small.sum()
    assert ax.get_ylim()[0] == pytest.approx(plots.SINGULAR_FLOOR)
    assert "singular" in " ".join(t.get_text() for t in ax.get_legend().get_texts())
    plots._pyplot().close(figure)


def test_workspace_cloud_has_a_colour_bar(headless, kr16):
    cloud = workspace.wrist_cloud(kr16, np.radians(20))
    section = workspace.arm_section(kr16, 0.04)
    figure = plots.plot_workspace(cloud, section, workspace.top_section(kr16, section))
    bars = [ax for ax in figure.axes if ax.get_ylabel() == "wrist height z (m)"]
    assert len(bars) == 1
    low, high = bars[0].get_ylim()
    stride = max(1, len(cloud) // 20000)
    assert low == pytest.approx(cloud[::stride, 2].min()) and high == pytest.approx(cloud[::stride, 2].max())
    plots._pyplot().close(figure)


def test_animation_frames_are_stamped_with_their_time(headless, kr16, motion, tmp_path):
    import io

    from kr16_models.progress import Progress

    figure, draw, frames = plots.animation_frames(kr16, motion.q, max_frames=5, t=motion.t)
    for k in frames:
        draw(k)
        assert figure.stamp.get_text() == f"t = {motion.t[k]:6.3f} s"
    figure.canvas.draw()
    ax = figure.axes[0]
    for text in (ax.xaxis.label, ax.yaxis.label, ax.zaxis.label, ax.title, figure.stamp):
        extent = text.get_window_extent(figure.canvas.get_renderer())
        assert figure.bbox.x0 <= extent.x0 and extent.x1 <= figure.bbox.x1, text.get_text()
        assert figure.bbox.y0 <= extent.y0 and extent.y1 <= figure.bbox.y1, text.get_text()
    plots._pyplot().close(figure)
    with pytest.raises(ValueError, match="t: expected one time per state"):
        plots.animation_frames(kr16, motion.q, t=motion.t[:-1])

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    import tqdm  # noqa: F401
    terminal = Terminal()
    plots.animate(kr16, motion.q, tmp_path / "stamped.gif", max_frames=4, t=motion.t,
                  progress=Progress("kr16", stream=terminal))
    assert "frames of stamped.gif" in terminal.getvalue()
