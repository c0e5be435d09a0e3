"""Figures of the study: joint and tool motions, the arm as a 3-D stick figure, animations, the
workspace, manipulability, torques and tracking errors.

matplotlib is imported when a figure is first made (it is the optional ``plot`` extra). Without
a display (no DISPLAY / WAYLAND_DISPLAY on Linux, and no MPLBACKEND chosen) the Agg backend is
selected, so every function works headless; the interactive :func:`teach` window then still
builds (and can be saved) but does not open. Each function returns its Figure; :func:`save`
writes one and closes it.

Angles are plotted in degrees, lengths in metres, torques in N m.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from . import validation
from .analysis import wrist_point

#: Colours of the x, y, z axes of a drawn frame.
AXIS_COLOURS = ("tab:red", "tab:green", "tab:blue")


#: The extra that installs what this module draws with.
PLOT_EXTRA = "pip install 'kr16-models[plot]'"


def require_matplotlib() -> None:
    """Raise ImportError, one line naming the extra to install, if matplotlib is missing (the
    study calls this before any work)."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise ImportError(f"the figures need matplotlib, which is not installed: {PLOT_EXTRA}",
                          name="matplotlib") from None


def _pyplot():
    """matplotlib.pyplot, with the Agg backend when there is no display to draw on."""
    require_matplotlib()
    import matplotlib

    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if headless and not os.environ.get("MPLBACKEND"):
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(figure, path, dpi=110) -> str:
    """Write ``figure`` to ``path`` (format from the suffix) and close it; returns the path."""
    plt = _pyplot()
    from matplotlib.figure import Figure

    validation.instance(figure, "figure", Figure, "a matplotlib Figure")
    path = _output(path, "path")
    dpi = validation.positive(dpi, "dpi")
    figure.savefig(path, dpi=dpi)
    plt.close(figure)
    return str(path)


def _output(path, name):
    """A path to write, in a folder that exists (checked before anything is drawn)."""
    path = validation.path(path, name)
    if not path.parent.is_dir():
        raise ValueError(f"{name}: the folder {path.parent} does not exist")
    return path


def _times(t, name="t", count=None):
    """Sample times (T,), T = ``count`` if given."""
    t = np.asarray(validation.array(t, name, [(None,) if count is None else (count,)]))
    return t


def _series(value, name, count, width=None):
    """One row per sample: (count, width), any width if None (at least one column)."""
    value = np.asarray(validation.array(value, name, [(count, width)]))
    if value.shape[1] == 0:
        raise ValueError(f"{name}: expected at least one column, got shape {value.shape}")
    return value


def _joint_names(robot_or_count):
    if isinstance(robot_or_count, int):
        return [f"A{j + 1}" for j in range(robot_or_count)]
    return list(robot_or_count.model.joint_names)


# Time plots ----------------------------------------------------------------------------------
def plot_joints(t, q=None, qd=None, qdd=None, tau=None, joints=None, names=None, title=None):
    """Joint quantities against time, one panel per quantity given (the study's III.2, III.3, III.12).

    Parameters
    ----------
    t : array_like, shape (T,)
        Time (s).
    q, qd, qdd : array_like, shape (T, n), optional
        Positions (rad), velocities (rad/s), accelerations (rad/s^2): plotted in degrees.
    tau : array_like, shape (T, n), optional
        Torques (N m).
    joints : sequence of int, optional
        The joints drawn (all by default).
    names : sequence of str, optional
        Joint labels (A1, A2, ... by default).
    """
    plt = _pyplot()
    t = _times(t)
    given = [(name, value, label, scale) for name, value, label, scale in (
        ("q", q, "q (deg)", np.degrees(1.0)), ("qd", qd, "qd (deg/s)", np.degrees(1.0)),
        ("qdd", qdd, "qdd (deg/s$^2$)", np.degrees(1.0)), ("tau", tau, "tau (N m)", 1.0))
        if value is not None]
    if not given:
        raise ValueError("q: give at least one of q, qd, qdd, tau")
    # Each quantity one row per time, all with the joint count of the first one given.
    n = _series(given[0][1], given[0][0], len(t)).shape[1]
    panels = [(_series(value, name, len(t), n), label, scale)
              for name, value, label, scale in given]
    joints = range(n) if joints is None else [validation.integer(j, "joints", minimum=0,
                                                                 maximum=n - 1) for j in joints]
    names = _joint_names(n) if names is None else [validation.text(k, "names") for k in names]
    if len(names) < n:
        raise ValueError(f"names: expected {n} joint names, got {len(names)}")
    figure, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(7, 2.2 * len(panels) + 0.8),
                                squeeze=False)
    for ax, (value, label, scale) in zip(axes[:, 0], panels):
        for j in joints:
            ax.plot(t, scale * np.asarray(value)[:, j], label=names[j])
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize="small", ncol=min(len(list(joints)), 6))
    axes[-1, 0].set_xlabel("t (s)")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return figure


def plot_tool_path(robot, t, q, title=None):
    """Tool position against time and the path in 3-D (the study's III.4 and III.5).

    The path is drawn at equal scale in every direction, with its shadow on the plane below
    it, so that a motion along any axis shows (a straight line along y as well as an arc in
    the x-z plane).

    Parameters
    ----------
    robot : Robot
    t : array_like, shape (T,)
    q : array_like, shape (T, n)
    """
    validation.robot(robot)
    plt = _pyplot()
    t = _times(t)
    q = _series(q, "q", len(t), robot.n)
    p = robot.fkine(q)[:, :3, 3]
    figure = plt.figure(figsize=(11, 5))
    grid = figure.add_gridspec(1, 2, width_ratios=(1, 1))
    left = figure.add_subplot(grid[0])
    for k, axis in enumerate("xyz"):
        left.plot(t, p[:, k], label=axis)
    left.set_xlabel("t (s)")
    left.set_ylabel("tool position (m)")
    left.legend()
    left.grid(True, alpha=0.3)
    right = figure.add_subplot(grid[1], projection="3d")
    low, high = _cube(p)
    right.plot(p[:, 0], p[:, 1], np.full(len(p), low[2]), "-", color="0.7", lw=1.5,
               label="shadow")
    right.plot(*p.T, "k-", lw=1.5, label="tool path")
    right.plot(*p[0], "go", label="start")
    right.plot(*p[-1], "rs", label="end")
    right.set_xlim(low[0], high[0])
    right.set_ylim(low[1], high[1])
    right.set_zlim(low[2], high[2])
    right.set_box_aspect((1, 1, 1))
    right.set_xlabel("x (m)")
    right.set_ylabel("y (m)")
    right.set_zlabel("z (m)")
    right.legend(fontsize="small", loc="upper center", bbox_to_anchor=(0.5, 1.02), ncol=4,
                 frameon=False)
    length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    right.set_title(f"path in 3-D, equal scale: {length:.3f} m long, "
                    f"{np.linalg.norm(p[-1] - p[0]):.3f} m from start to end", fontsize="small",
                    pad=18)
    if title:
        figure.suptitle(title)
    figure.subplots_adjust(left=0.08, right=0.97, bottom=0.12, top=0.85, wspace=0.08)
    return figure


def _cube(points, pad=0.08):
    """(low, high) of a cube around ``points`` (K, 3), for an equal-scale 3-D axis."""
    low, high = points.min(axis=0), points.max(axis=0)
    centre, span = (low + high) / 2, max(float(np.max(high - low)), 1e-3) * (1 + 2 * pad)
    return centre - span / 2, centre + span / 2


# The arm in 3-D ------------------------------------------------------------------------------
def _skeleton(robot, q):
    """Stick-figure vertices (K, 3) and frame poses (n + 1, 4, 4) of one state, world frame.
    (``q``: checked, (n,)).

    Each link is drawn as its two DH displacements, so the figure follows the real offsets
    (the column, the shoulder offset, the elbow offset) instead of joining frame origins:
    standard DH o_(i-1) -> o_(i-1) + d_i z_(i-1) -> o_i; modified DH o_(i-1) -> o_(i-1) +
    a_(i-1) x_(i-1) -> o_i.
    """
    q = np.asarray(validation.vector(q, robot.n, "q"))
    model = robot.model
    frames = np.concatenate([robot.base[None], robot.link_frames(q)], axis=0)
    prismatic = np.array([kind == "prismatic" for kind in model.joint_types])
    d = model.d + np.where(prismatic, model.sign * np.asarray(q, dtype=float), 0.0)
    points = [frames[0, :3, 3]]
    for i in range(robot.n):
        if model.convention == "chain":  # no DH displacements: straight to the joint
            corner = frames[i, :3, 3]
        elif model.convention == "modified":
            corner = frames[i, :3, 3] + model.a[i] * frames[i, :3, 0]
        else:
            corner = frames[i, :3, 3] + d[i] * frames[i, :3, 2]
        points += [corner, frames[i + 1, :3, 3]]
    tool = robot.fkine(q)
    points.append(tool[:3, 3])
    return np.array(points), np.concatenate([frames, tool[None]], axis=0)


def _link_length(robot) -> float:
    """Sum of the DH lengths and the tool offset (m): a scale for the drawn frame triads."""
    m = robot.model
    return float(np.sum(np.abs(m.a)) + np.sum(np.abs(m.d)) + np.linalg.norm(robot.tool[:3, 3]))


class StickFigure:
    """The arm drawn in a 3-D axis; :meth:`update` moves it (used by the animation and the sliders).

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
    robot : Robot
    q : array_like, shape (n,)
    frames : {"tool", "all", "none"}
        Which coordinate frames to draw as RGB triads (x, y, z).
    shadow : bool
        Draw the figure's projection on the floor (the plane z = base height), which helps to read
        the 3-D pose, as in the study's figures.
    color : str
    label : str, optional
    frame_length : float, optional
        Triad size (m), 6 % of the summed link lengths by default.
    """

    def __init__(self, ax, robot, q, frames="tool", shadow=True, color="tab:orange", label=None,
                 frame_length=None):
        validation.robot(robot)
        if frames not in ("tool", "all", "none"):
            raise ValueError(f"frames: expected 'tool', 'all' or 'none', got {frames!r}")
        self.ax, self.robot, self.frames = ax, robot, frames
        self.floor = float(robot.base[2, 3])
        self.frame_length = 0.06 * _link_length(robot) if frame_length is None else frame_length
        points, poses = _skeleton(robot, q)
        self.links, = ax.plot(*points.T, "-o", color=color, lw=4, ms=4, label=label,
                              markerfacecolor="k")
        self.shadow = None
        if shadow:
            self.shadow, = ax.plot(points[:, 0], points[:, 1], np.full(len(points), self.floor),
                                   "-", color="0.55", lw=3, alpha=0.6)
        count = {"tool": 1, "all": len(poses), "none": 0}[frames]
        self.triads = [[ax.plot([], [], [], color=c, lw=1.5)[0] for c in AXIS_COLOURS]
                       for _ in range(count)]
        self._draw_triads(poses)

    def _draw_triads(self, poses):
        chosen = poses[-1:] if self.frames == "tool" else poses[:len(self.triads)]
        for triad, T in zip(self.triads, chosen):
            for k, line in enumerate(triad):
                end = T[:3, 3] + self.frame_length * T[:3, k]
                line.set_data_3d(*np.stack([T[:3, 3], end], axis=1))

    def update(self, q):
        """Move the figure to joint state q (n,); returns the changed artists."""
        points, poses = _skeleton(self.robot, q)
        self.links.set_data_3d(*points.T)
        artists = [self.links]
        if self.shadow is not None:
            self.shadow.set_data_3d(points[:, 0], points[:, 1], np.full(len(points), self.floor))
            artists.append(self.shadow)
        self._draw_triads(poses)
        return artists + [line for triad in self.triads for line in triad]


def _fit_scene(ax, robots, states):
    """Equal-scale limits around every stick figure of ``states`` (per robot), and a floor grid.

    Parameters
    ----------
    robots : sequence of Robot
    states : sequence of array_like, shape (K, n)
        The states each robot will be drawn in (all frames of an animation, a sample of the joint
        space for the teach window), so that the limits never have to change.
    """
    points = np.concatenate([_skeleton(robot, q)[0] for robot, qs in zip(robots, states)
                             for q in np.atleast_2d(qs)])
    floor = min(float(robot.base[2, 3]) for robot in robots)
    low = np.minimum(points.min(axis=0), [np.inf, np.inf, floor])
    high = points.max(axis=0)
    pad = 0.08 * np.max(high - low)
    low, high = low - pad, high + pad
    low[2] = floor
    # Same span in x and y (centred on the figure), so that a turn of A1 keeps the scale.
    centre, span = (low[:2] + high[:2]) / 2, np.max(high[:2] - low[:2])
    low[:2], high[:2] = centre - span / 2, centre + span / 2
    high[2] = max(high[2], floor + 0.5 * span)  # a flat scene still gets a readable z axis
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(high - low)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    for x in np.linspace(low[0], high[0], 6):
        ax.plot([x, x], [low[1], high[1]], [floor, floor], color="0.85", lw=0.6)
    for y in np.linspace(low[1], high[1], 6):
        ax.plot([low[0], high[0]], [y, y], [floor, floor], color="0.85", lw=0.6)


def _joint_space_sample(robot, count=200):
    """Seeded random states within the limits: the reach of the arm for fixed plot limits."""
    return robot.random_q(count, rng=0)


def plot_robot(robot, q, frames="all", shadow=True, title=None, ax=None):
    """The arm at one state as a 3-D stick figure with its frames and a floor shadow (III.6).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (n,)
    frames : {"tool", "all", "none"}
    shadow : bool
    ax : Axes3D, optional
        Draw into this axis instead of a new figure.

    Returns
    -------
    Figure
    """
    validation.robot(robot)
    plt = _pyplot()
    if ax is None:
        figure = plt.figure(figsize=(6, 6))
        ax = figure.add_subplot(projection="3d")
    figure = ax.figure
    StickFigure(ax, robot, q, frames=frames, shadow=shadow)
    # The data sheets' reference point, where the workspace figures are measured.
    ax.scatter(*wrist_point(robot, q), color="k", marker="x", s=40, label="wrist point (A4 x A5)")
    ax.legend(loc="upper left", fontsize="small")
    _fit_scene(ax, [robot], [q])
    ax.set_title(title or f"{robot.model.title}, q = {np.round(np.degrees(q), 1).tolist()} deg",
                 fontsize="small")
    return figure


#: (elevation, azimuth) in degrees of the views of :func:`plot_views`, and the axis each
#: orthographic view looks along (its tick labels are hidden).
VIEWS = {"perspective": (25, -60, None), "front (y-z)": (0, 0, "x"), "side (x-z)": (0, -90, "y"),
         "top (x-y)": (90, -90, "z")}


def plot_views(robot, q, title=None):
    """Several views of the same robot at one state (the study's III.8)."""
    validation.robot(robot)
    plt = _pyplot()
    figure = plt.figure(figsize=(10, 9))
    for k, (name, (elevation, azimuth, along)) in enumerate(VIEWS.items()):
        ax = figure.add_subplot(2, 2, k + 1, projection="3d")
        StickFigure(ax, robot, q, frames="tool", shadow=elevation < 80)
        _fit_scene(ax, [robot], [q])
        ax.view_init(elevation, azimuth)
        if along is not None:
            ax.set_proj_type("ortho")
            getattr(ax, f"set_{along}ticklabels")([])
            getattr(ax, f"set_{along}label")("")
        ax.set_title(name)
    figure.suptitle(title or f"{robot.model.title}: four views of one pose")
    figure.tight_layout()
    return figure


def plot_scene(robots, qs, labels=None, title=None):
    """Several robots, each at its own base placement, in one scene (the study's III.7).

    Parameters
    ----------
    robots : sequence of Robot
        Typically copies of one robot with different ``base`` transforms.
    qs : sequence of array_like, shape (n,)
    labels : sequence of str, optional
    """
    plt = _pyplot()
    robots = [validation.robot(robot, "robots") for robot in
              validation.instance(robots, "robots", (list, tuple), "a list of Robot")]
    qs = [validation.vector(q, robot.n, "qs") for q, robot in
          zip(validation.instance(qs, "qs", (list, tuple), "a list of states"), robots)]
    if not robots or len(qs) != len(robots):
        raise ValueError(f"qs: expected one state per robot ({len(robots)}), got {len(qs)}")
    figure = plt.figure(figsize=(8, 6))
    ax = figure.add_subplot(projection="3d")
    colours = ("tab:orange", "tab:blue", "tab:green", "tab:purple")
    labels = labels or [f"robot {k + 1}" for k in range(len(robots))]
    for k, (robot, q, label) in enumerate(zip(robots, qs, labels)):
        StickFigure(ax, robot, q, frames="tool", color=colours[k % len(colours)], label=label)
    _fit_scene(ax, robots, qs)
    ax.legend(loc="upper left")
    ax.set_title(title or "Two robots with different base placements")
    return figure


def animate(robot, q, path, fps=12, max_frames=48, title=None, t=None, progress=None) -> str:
    """Save the arm moving along a joint trajectory as an animated GIF (the study's III.17).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (T, n)
    path : str or Path
        Output file (.gif).
    fps : int
        Frames per second of the GIF.
    max_frames : int
        The trajectory is subsampled evenly to at most this many frames (GIF size).
    title : str, optional
    t : array_like, shape (T,), optional
        Time of each state (s): each frame is stamped with it.
    progress : kr16_models.progress.Progress, optional
        Shows a bar while the frames are drawn.

    Returns
    -------
    str
        The path written.
    """
    validation.robot(robot)
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = _output(path, "path")
    fps = validation.integer(fps, "fps", minimum=1, maximum=MAX_FPS)
    if progress is not None:
        from .progress import Progress

        validation.instance(progress, "progress", Progress)
    figure, draw, frames = animation_frames(robot, q, max_frames, title, t)
    animation = FuncAnimation(figure, draw, frames=frames, blit=False)
    bar = progress.bar(f"frames of {Path(path).name}", len(frames)) if progress else None
    callback = None if bar is None else (lambda done, total: bar.update())
    try:
        animation.save(str(path), writer=PillowWriter(fps=fps), progress_callback=callback)
    finally:
        if bar is not None:
            bar.close()
        plt.close(figure)
    return str(path)


def animation_frames(robot, q, max_frames=48, title=None, t=None):
    """The figure of :func:`animate`, its ``draw(k)`` (the arm at state k, stamped with
    ``t[k]``) and the state indices of the frames."""
    validation.robot(robot)
    plt = _pyplot()
    q = np.asarray(validation.batch(q, robot.n, "q"))
    if len(q) == 0:
        raise ValueError("q: expected at least one state, got shape (0, n)")
    max_frames = validation.integer(max_frames, "max_frames", minimum=1, maximum=MAX_FRAMES)
    if t is not None:
        t = np.asarray(validation.array(t, "t"))
        if t.shape != (len(q),):
            raise ValueError(f"t: expected one time per state, shape ({len(q)},), got {t.shape}")
    frames = np.unique(np.linspace(0, len(q) - 1, min(max_frames, len(q))).round().astype(int))
    figure = plt.figure(figsize=(5.4, 5))
    ax = figure.add_subplot(projection="3d")
    figure.subplots_adjust(left=0.0, right=0.84, bottom=0.06, top=0.92)  # room for "z (m)"
    stick = StickFigure(ax, robot, q[frames[0]], frames="tool")
    _fit_scene(ax, [robot], [q[frames]])
    ax.set_title(title or robot.model.title, fontsize="small")
    figure.stamp = figure.text(0.03, 0.03, "", family="monospace")

    def draw(k):
        if t is not None:
            figure.stamp.set_text(f"t = {t[k]:6.3f} s")
        return stick.update(q[k]) + [figure.stamp]

    draw(frames[0])
    return figure, draw, frames


def teach(robot, q=None):
    """An interactive window with one slider per joint that moves the arm (the study's III.9).

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (n,), optional
        Initial state (zero by default).

    Returns
    -------
    figure : Figure
    sliders : list of matplotlib.widgets.Slider
        Keep a reference: a slider that is garbage-collected stops responding. ``sliders[j].set_val``
        (degrees) moves joint j as dragging does. Under a non-interactive backend the window
        builds but does not open; call ``matplotlib.pyplot.show()`` to use it with a display.
    """
    validation.robot(robot)
    plt = _pyplot()
    from matplotlib.widgets import Slider

    q = np.zeros(robot.n) if q is None else np.array(validation.vector(q, robot.n, "q"))
    figure = plt.figure(figsize=(9, 6))
    ax = figure.add_axes((0.0, 0.05, 0.6, 0.9), projection="3d")
    stick = StickFigure(ax, robot, q, frames="all")
    _fit_scene(ax, [robot], [_joint_space_sample(robot)])
    readout = figure.text(0.63, 0.06, "", family="monospace", fontsize="small")
    low = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    high = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    sliders = []

    def show_pose():
        x = robot.pose_rpy(q)
        readout.set_text("tool x y z (m)  {:7.3f} {:7.3f} {:7.3f}\nroll pitch yaw  {:7.1f} {:7.1f} {:7.1f} deg"
                         .format(*x[:3], *np.degrees(x[3:])))

    def moved(_value):
        q[:] = np.radians([s.val for s in sliders])
        stick.update(q)
        show_pose()
        figure.canvas.draw_idle()

    names = _joint_names(robot)
    for j in range(robot.n):
        slider_ax = figure.add_axes((0.68, 0.88 - 0.11 * j, 0.25, 0.04))
        slider = Slider(slider_ax, names[j], np.degrees(low[j]), np.degrees(high[j]),
                        valinit=np.degrees(q[j]), valfmt="%.1f")
        slider.on_changed(moved)
        sliders.append(slider)
    show_pose()
    ax.set_title(f"{robot.model.title}: teach")
    return figure, sliders


# Analysis figures ----------------------------------------------------------------------------
def plot_workspace(cloud, section, top, title=None, max_points=20000):
    """The wrist-point envelope: point cloud, side section (x-z) and top section (x-y).

    Parameters
    ----------
    cloud : ndarray, shape (N, 3)
        Wrist points (base frame), from :func:`kr16_models.workspace.wrist_cloud`.
    section : ArmSection
    top : TopSection
    max_points : int
        The cloud is subsampled evenly to at most this many points.
    """
    plt = _pyplot()
    from .workspace import ArmSection, TopSection

    cloud = np.asarray(validation.array(cloud, "cloud", [(None, 3)]))
    validation.instance(section, "section", ArmSection)
    validation.instance(top, "top", TopSection)
    max_points = validation.integer(max_points, "max_points", minimum=1)
    figure = plt.figure(figsize=(16, 5.2))
    grid = figure.add_gridspec(1, 3, width_ratios=(1.35, 1, 1))
    ax = figure.add_subplot(grid[0], projection="3d")
    stride = max(1, len(cloud) // max_points)
    sample = cloud[::stride]
    cloud_points = ax.scatter(*sample.T, s=0.5, c=sample[:, 2], cmap="viridis", alpha=0.4)
    # Opaque in the colour bar, which reads the colours as heights.
    colours = figure.colorbar(cloud_points, ax=ax, shrink=0.6, pad=0.16)
    colours.solids.set_alpha(1.0)
    colours.set_label("wrist height z (m)")
    half = top.rho_max * 1.05
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_box_aspect((1, 1, (np.ptp(sample[:, 2]) + 0.1) / (2 * half)))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(f"wrist point, {len(cloud)} samples")

    side = figure.add_subplot(grid[1])
    side.pcolormesh(section.x_edges, section.z_edges, section.occupied.T, cmap="Blues", vmin=0, vmax=1.6)
    xc = (section.x_edges[:-1] + section.x_edges[1:]) / 2
    zc = (section.z_edges[:-1] + section.z_edges[1:]) / 2
    side.contour(xc, zc, section.occupied.T.astype(float), levels=[0.5], colors="k", linewidths=1)
    side.axvline(0.0, color="0.4", lw=0.8, ls="--")
    side.set_aspect("equal")
    side.set_xlabel("x (m), arm plane at A1 = 0")
    side.set_ylabel("z (m)")
    side.set_title(f"side section ({1e3 * section.cell:.0f} mm cells)")

    plan = figure.add_subplot(grid[2])
    plan.pcolormesh(top.edges, top.edges, top.occupied.T, cmap="Blues", vmin=0, vmax=1.6)
    centres = (top.edges[:-1] + top.edges[1:]) / 2
    plan.contour(centres, centres, top.occupied.T.astype(float), levels=[0.5], colors="k", linewidths=1)
    plan.set_aspect("equal")
    plan.set_xlabel("x (m)")
    plan.set_ylabel("y (m)")
    plan.set_title(f"top section: radius {top.rho_min:.3f} .. {top.rho_max:.3f} m")
    if title:
        figure.suptitle(title)
    # tight_layout leaves no room for the labels of the 3-D axis and clips the bottom ones.
    figure.subplots_adjust(left=0.01, right=0.98, bottom=0.12, top=0.86, wspace=0.25)
    return figure


def plot_measures(t, measures, title=None, ylabel=None, log=False):
    """Scalar measures along a trajectory, one curve each (manipulability, singularity measures).

    Parameters
    ----------
    t : array_like, shape (T,)
    measures : dict of str -> array_like, shape (T,)
    log : bool
        Logarithmic y axis.
    """
    plt = _pyplot()
    t = _times(t)
    validation.instance(measures, "measures", dict, "a dict of name -> values (T,)")
    if not measures:
        raise ValueError("measures: expected at least one measure")
    measures = {validation.text(name, "measures"): _times(values, "measures", len(t))
                for name, values in measures.items()}
    figure, ax = plt.subplots(figsize=(7, 3.8))
    for name, values in measures.items():
        ax.plot(t, values, label=name)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    if ylabel:
        ax.set_ylabel(ylabel)
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    if title:
        ax.set_title(title)
    figure.tight_layout()
    return figure


#: The axis of gravity's share of the torque: beyond it the ratio is marked, not drawn.
SHARE_RANGE = (-1.5, 2.5)


def plot_manipulability(t, q, robot, title=None):
    """Manipulability and singularity measures along a trajectory, grouped by unit: the
    dimensionless ratios (1 = isotropic or far from the singularity, 0 = singular), Yoshikawa's
    measure (m^3 for a 6R arm), both on log scales, and the wrist point's distance from axis 1
    (m), each panel with its unit.

    Parameters
    ----------
    t : array_like, shape (T,)
    q : array_like, shape (T, n)
    robot : Robot
    """
    validation.robot(robot)
    from . import analysis

    plt = _pyplot()
    t = _times(t)
    q = _series(q, "q", len(t), robot.n)
    measures = analysis.singularity_measures(robot, q)
    linear_rows = 3  # J0's rows that carry metres: three for a spatial arm
    panels = [
        ("ratio (dimensionless)", True, {
            "1 / cond(J0)": analysis.manipulability(robot, q, "invcondition"),
            "Asada (translation)": analysis.manipulability(robot, q, "asada", "trans"),
            "wrist abs(sin theta5)": np.abs(measures.wrist),
            "elbow abs(sin beta)": np.abs(measures.elbow)}),
        (f"sqrt(det J0 J0$^T$) (m$^{linear_rows}$)", True, {
            "Yoshikawa": analysis.manipulability(robot, q)}),
        ("distance (m)", False, {"wrist point from axis 1 (shoulder)": measures.shoulder})]
    figure, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(7.5, 7.5))
    for ax, (ylabel, log, curves) in zip(axes, panels):
        for name, values in curves.items():
            values = np.asarray(values, dtype=float)
            # A measure that is exactly 0 (singular) is drawn at the floor of the log axis.
            ax.plot(t, np.maximum(values, 1e-12) if log else values, label=name)
        if log:
            ax.set_yscale("log")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small", loc="lower left")
    axes[-1].set_xlabel("t (s)")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return figure


def plot_gravity_share(t, share, joints=(0, 1, 2), names=None, title=None):
    """Total and gravity torques, and gravity's share, along a trajectory (III.12 - III.14).

    Parameters
    ----------
    t : array_like, shape (T,)
    share : GravityShare
    joints : sequence of int
    """
    plt = _pyplot()
    from .analysis import GravityShare

    validation.instance(share, "share", GravityShare)
    t = _times(t, "t", len(share.tau))
    joints = [validation.integer(j, "joints", minimum=0, maximum=share.tau.shape[1] - 1)
              for j in joints]
    names = _joint_names(share.tau.shape[1]) if names is None else names
    figure, axes = plt.subplots(2, len(joints), figsize=(4 * len(joints), 6), sharex=True, squeeze=False)
    for column, j in enumerate(joints):
        top, bottom = axes[0, column], axes[1, column]
        top.plot(t, share.tau[:, j], label="total")
        top.plot(t, share.gravity[:, j], "--", label="gravity")
        top.set_title(f"{names[j]}")
        top.set_ylabel("torque (N m)")
        top.grid(True, alpha=0.3)
        # The ratio grows without bound where the total torque crosses zero: the curve is
        # clipped to the axis and the samples beyond it are marked on its edge.
        ratio = np.asarray(share.share[:, j], dtype=float)
        bottom.plot(t, np.clip(ratio, *SHARE_RANGE), color="tab:blue")
        for beyond, edge, marker, text in ((ratio > SHARE_RANGE[1], SHARE_RANGE[1], "^", "above"),
                                           (ratio < SHARE_RANGE[0], SHARE_RANGE[0], "v", "below")):
            if beyond.any():
                bottom.plot(np.asarray(t)[beyond], np.full(beyond.sum(), edge), marker,
                            color="tab:red", ms=4, label=f"{text} {edge:g} (off the axis)")
        bottom.set_ylabel("gravity / total")
        bottom.set_xlabel("t (s)")
        span = SHARE_RANGE[1] - SHARE_RANGE[0]
        bottom.set_ylim(SHARE_RANGE[0] - 0.05 * span, SHARE_RANGE[1] + 0.05 * span)
        bottom.grid(True, alpha=0.3)
        if not np.all((ratio >= SHARE_RANGE[0]) & (ratio <= SHARE_RANGE[1]) | np.isnan(ratio)):
            bottom.legend(fontsize="x-small", loc="lower right")
    axes[0, 0].legend(fontsize="small")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return figure


def plot_inertia(t, m11, q2_grid, q3_grid, m11_grid, title=None):
    """M_11 along a trajectory and over the (A2, A3) plane (the study's III.15).

    Parameters
    ----------
    t : array_like, shape (T,)
    m11 : array_like, shape (T,)
        M_11 along the trajectory (kg m^2).
    q2_grid, q3_grid : array_like, shape (a,), (b,)
        Grid of A2 and A3 (rad).
    m11_grid : array_like, shape (a, b)
        M_11 at each grid point (kg m^2).
    """
    plt = _pyplot()
    t = _times(t)
    m11 = _times(m11, "m11", len(t))
    q2_grid = _times(q2_grid, "q2_grid")
    q3_grid = _times(q3_grid, "q3_grid")
    m11_grid = validation.array(m11_grid, "m11_grid", [(len(q2_grid), len(q3_grid))])
    figure = plt.figure(figsize=(12, 4.5))
    left = figure.add_subplot(1, 2, 1)
    left.plot(t, m11)
    left.set_xlabel("t (s)")
    left.set_ylabel("M$_{11}$ (kg m$^2$)")
    left.set_title("inertia seen by axis 1 along the trajectory")
    left.grid(True, alpha=0.3)
    right = figure.add_subplot(1, 2, 2, projection="3d")
    Q2, Q3 = np.meshgrid(np.degrees(q2_grid), np.degrees(q3_grid), indexing="ij")
    right.plot_surface(Q2, Q3, m11_grid, cmap="viridis", linewidth=0, antialiased=True)
    right.set_xlabel("A2 (deg)")
    right.set_ylabel("A3 (deg)")
    right.set_zlabel("M$_{11}$ (kg m$^2$)")
    right.set_title("M$_{11}$(A2, A3), other axes at 0")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return figure


def plot_tracking(results, title=None):
    """Tool position and orientation errors of several controlled motions against time.

    Parameters
    ----------
    results : sequence of Tracking
    """
    plt = _pyplot()
    from .control import Tracking

    results = [validation.instance(result, "results", Tracking) for result in
               validation.instance(results, "results", (list, tuple), "a list of Tracking")]
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    # Logarithmic axes with a floor, so that an exact law's integration-level error stays visible.
    floor = 1e-9
    for result in results:
        top.plot(result.t, np.maximum(1e3 * result.position_error, floor), label=result.name)
        bottom.plot(result.t, np.maximum(np.degrees(result.orientation_error), floor), label=result.name)
    top.set_ylabel("position error (mm)")
    bottom.set_ylabel("orientation error (deg)")
    bottom.set_xlabel(f"t (s)   (errors below {floor:g} drawn at {floor:g})")
    for ax in (top, bottom):
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    top.legend(fontsize="small", ncol=2)
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    return figure


#: Most frames per second and frames of an animation (a GIF player shows no more; the bounds
#: refuse a count typed for something else before any frame is drawn).
MAX_FPS = 100
MAX_FRAMES = 10_000

#: Singular values below this are drawn as a marker on the axis floor ("about 0").
SINGULAR_FLOOR = 1e-6


def plot_singular_values(labels, sigma, title=None):
    """Singular values of J at a few poses, as grouped bars (log scale); a value below
    SINGULAR_FLOOR (a lost direction: the pose is singular) is marked on the axis floor.

    Parameters
    ----------
    labels : sequence of str, length P
    sigma : array_like, shape (P, k)
    """
    plt = _pyplot()
    labels = [validation.text(label, "labels") for label in
              validation.instance(labels, "labels", (list, tuple), "a list of str")]
    sigma = np.asarray(validation.array(sigma, "sigma", [(len(labels), None)]))
    figure, ax = plt.subplots(figsize=(8, 4.2))
    count = sigma.shape[1]
    width = 0.8 / count
    zero_label = f"$\\sigma$ < {SINGULAR_FLOOR:g} (singular)"
    for k in range(count):
        x = np.arange(len(labels)) + (k - (count - 1) / 2) * width
        bars = ax.bar(x, np.maximum(sigma[:, k], SINGULAR_FLOOR), width,
                      label=f"$\\sigma_{k + 1}$")
        small = sigma[:, k] < SINGULAR_FLOOR
        if small.any():
            ax.plot(x[small], np.full(small.sum(), 2 * SINGULAR_FLOOR), "x", color="k", ms=8,
                    mew=2, label=zero_label)
            zero_label = None
            for xk in x[small]:
                ax.annotate("0", (xk, 3 * SINGULAR_FLOOR), ha="center", va="bottom",
                            fontsize="small", color=bars.patches[0].get_facecolor())
    ax.set_yscale("log")
    ax.set_ylim(SINGULAR_FLOOR, None)
    ax.set_xticks(np.arange(len(labels)), labels)
    # Beside the bars, not over them.
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_ylabel("singular value of J$_0$\n(m per rad and rad per rad: mixed rows)")
    ax.grid(True, axis="y", alpha=0.3)
    if title:
        ax.set_title(title)
    figure.tight_layout()
    return figure
