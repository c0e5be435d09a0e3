"""The numpy API over one robot's compiled kernels.

Every method takes one state (shape ``(n,)``) or a batch (shape ``(N, n)``) and returns full
float64 arrays: ``shape`` for one state, ``(N,) + shape`` for a batch. Inputs are checked once,
in the compiled wrapper, with errors that name the argument and the shape received. Joint values
are the controller's axis values (KUKA A1..A6 in radians for the KR16).
"""

from __future__ import annotations

import copy
import importlib
import json
import pkgutil

import numpy as np

from . import ikine as _inverse_kinematics
from . import ikine_numeric as _numeric_inverse_kinematics
from . import validation
from .model import PARAMETERS_PER_LINK, RobotModel
from .naming import runtime_modules
from .parameters import add_payload, real_array
from .parameters import check as check_parameters
from .parameters import load as load_parameters

DEFAULT_ROBOT = "kr16"


def available() -> list:
    """Names of the robots compiled into this installation, sorted."""
    import kr16_models

    runtime = runtime_modules()
    names = [m.name[1:] for m in pkgutil.iter_modules(kr16_models.__path__)
             if m.name.startswith("_") and m.name not in runtime and not m.ispkg]
    return sorted(names)


def _transform(value, name) -> np.ndarray:
    """A rigid transform (4, 4), checked by :func:`kr16_models.validation.transforms` (the
    check every pose given to the inverse kinematics goes through too)."""
    return np.array(validation.transforms(value, name, batch=False), dtype=float, order="C")


class Robot:
    """A serial arm with compiled closed-form models.

    Parameters
    ----------
    name : str
        A compiled robot (see :func:`available`); ``"kr16"`` (KUKA KR 16-2) by default.

    Attributes
    ----------
    model : RobotModel
        DH table, limits, speeds, default parameters, as generated.

    The kernels take the parameters, gravity, base and tool at run time; while the robot keeps
    the description's values, its methods are the faster kernels generated with those values
    compiled in (see :attr:`specialised`). Both give the same results to rounding.
    """

    def __init__(self, name: str = DEFAULT_ROBOT):
        try:
            self._kernels = importlib.import_module(f"kr16_models._{name}")
        except ModuleNotFoundError:
            raise ValueError(f"robot: no compiled robot named {name!r}; "
                             f"available: {', '.join(available())}") from None
        self.model = RobotModel.from_metadata(self._kernels.METADATA)
        self._base = np.ascontiguousarray(self.model.base)
        self._tool = np.ascontiguousarray(self.model.tool)
        self._gravity = np.array(self.model.gravity)
        self._gravity0 = self._base[:3, :3].T @ self._gravity
        self._parameters = np.ascontiguousarray(self.model.parameters.reshape(-1))
        self._nominal = {"parameters": self._parameters.copy(), "gravity": self._gravity0.copy(),
                         "base": self._base.copy(), "tool": self._tool.copy()}
        layout = json.loads(self._kernels.KERNELS)
        # <model>_nominal has the description's constants compiled in: those of the inputs of
        # <model> it lacks.
        self._constants_of = {
            name[:-len("_nominal")]: tuple(
                {a["name"] for a in layout[name[:-len("_nominal")]]["inputs"]}
                - {a["name"] for a in layout[name]["inputs"]})
            for name in sorted(layout) if name.endswith("_nominal")}
        self._select_kernels()

    #: The methods that are a call of one kernel with the robot's constants.
    _KERNEL_METHODS = ("fkine", "link_frames", "pose_rpy", "jacob0", "jacobe", "jacob_analytic",
                       "jdot_qd", "inertia", "coriolis", "gravload", "friction", "rne",
                       "regressor", "energy")

    def _select_kernels(self):
        """After any change of the parameters, base, tool or gravity.

        A model whose kernel has a variant specialised on the description's constants
        (``<model>_nominal``, with them compiled in) uses it while the robot keeps the constants
        it compiled in (parameters, gravity in frame 0, base, tool): the method is then that
        compiled function itself, set on the instance, which takes the same arguments; otherwise
        the class's method calls the general kernel with the robot's constants.
        """
        current = {"parameters": self._parameters, "gravity": self._gravity0,
                   "base": self._base, "tool": self._tool}
        kept = {name for name, value in current.items()
                if np.array_equal(value, self._nominal[name])}
        self._specialised = frozenset(model for model, constants in self._constants_of.items()
                                      if kept.issuperset(constants))
        for model in self._KERNEL_METHODS:
            if model in self._specialised:
                self.__dict__[model] = getattr(self._kernels, f"{model}_nominal")
            else:
                self.__dict__.pop(model, None)

    @property
    def specialised(self) -> tuple:
        """The models currently computed by a kernel specialised on the description's
        constants (a model drops out once a constant it compiled in is changed)."""
        return tuple(sorted(self._specialised))

    # Metadata ---------------------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.model.name

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.model.n

    @property
    def q_min(self) -> np.ndarray:
        return self.model.q_min.copy()

    @property
    def q_max(self) -> np.ndarray:
        return self.model.q_max.copy()

    @property
    def qd_max(self) -> np.ndarray:
        return self.model.qd_max.copy()

    @property
    def qdd_max(self) -> np.ndarray:
        return self.model.qdd_max.copy()

    def dh_table(self) -> dict:
        """The DH rows: convention, and arrays a, alpha, d, theta (offsets), sign, type."""
        m = self.model
        return {"convention": m.convention, "a": m.a.copy(), "alpha": m.alpha.copy(),
                "d": m.d.copy(), "theta": m.theta.copy(), "sign": m.sign.copy(),
                "type": m.joint_types}

    def within_limits(self, q) -> np.ndarray:
        """Whether each state lies within the joint limits: bool, shape () or (N,); q is (n,)
        or (N, n) finite joint values."""
        q = np.asarray(validation.states(q, self.n, "q"))
        return np.all((q >= self.model.q_min) & (q <= self.model.q_max), axis=-1)

    def random_q(self, count=None, rng=None) -> np.ndarray:
        """Uniform random states within the limits (endless joints in [-pi, pi]): (n,) if
        ``count`` is None, else (count, n), count a non-negative integer."""
        if count is not None:
            count = validation.integer(count, "count", minimum=0)
            validation.result_size(count, 8 * self.n, "count", "the states")
        rng = np.random.default_rng(rng)
        low = np.where(np.isfinite(self.model.q_min), self.model.q_min, -np.pi)
        high = np.where(np.isfinite(self.model.q_max), self.model.q_max, np.pi)
        size = (self.n,) if count is None else (count, self.n)
        return rng.uniform(low, high, size)

    # Base and tool ----------------------------------------------------------------------
    @property
    def base(self) -> np.ndarray:
        """World pose of frame 0 (4x4); settable."""
        return self._base.copy()

    @base.setter
    def base(self, value):
        self._base = _transform(value, "base")
        self._gravity0 = self._base[:3, :3].T @ self._gravity
        self._select_kernels()

    @property
    def gravity(self) -> np.ndarray:
        """Gravity acceleration in the world frame (m/s^2), shape (3,); settable."""
        return self._gravity.copy()

    @gravity.setter
    def gravity(self, value):
        g = real_array(value, "gravity")
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity: expected 3 finite numbers, got {value!r}")
        self._gravity = g
        self._gravity0 = self._base[:3, :3].T @ g
        self._select_kernels()

    @property
    def parameters(self) -> np.ndarray:
        """Dynamic parameters, shape (n, 13), columns :data:`PARAMETER_NAMES`; settable with
        any physically consistent set (see :func:`kr16_models.parameters.check`)."""
        return self._parameters.reshape(self.n, PARAMETERS_PER_LINK).copy()

    @parameters.setter
    def parameters(self, value):
        self._parameters = check_parameters(value, self.n).reshape(-1)
        self._select_kernels()

    @property
    def tool(self) -> np.ndarray:
        """Pose of the tool in the last DH frame (4x4); settable."""
        return self._tool.copy()

    @tool.setter
    def tool(self, value):
        self._tool = _transform(value, "tool")
        self._select_kernels()

    # Kinematics -------------------------------------------------------------------------
    def fkine(self, q) -> np.ndarray:
        """World pose of the tool, ``base . 0T_n(q) . tool``: (4, 4) or (N, 4, 4)."""
        return self._kernels.fkine(q, self._base, self._tool)

    def link_frames(self, q) -> np.ndarray:
        """World poses of the DH frames 1..n: (n, 4, 4) or (N, n, 4, 4)."""
        return self._kernels.link_frames(q, self._base)

    def pose_rpy(self, q) -> np.ndarray:
        """Operational coordinates (x, y, z, roll, pitch, yaw), R = Rz(yaw) Ry(pitch) Rx(roll):
        (6,) or (N, 6); at pitch = +-pi/2, roll is 0."""
        return self._kernels.pose_rpy(q, self._base, self._tool)

    def jacob0(self, q) -> np.ndarray:
        """Geometric Jacobian in the world frame, rows (v, w) of the tool: (6, n) or (N, 6, n)."""
        return self._kernels.jacob0(q, self._base, self._tool)

    def jacobe(self, q) -> np.ndarray:
        """Geometric Jacobian in the tool frame: (6, n) or (N, 6, n)."""
        return self._kernels.jacobe(q, self._tool)

    def jacob_analytic(self, q) -> np.ndarray:
        """Analytic Jacobian of (x, y, z, roll, pitch, yaw): (6, n) or (N, 6, n)."""
        return self._kernels.jacob_analytic(q, self._base, self._tool)

    def jdot_qd(self, q, qd) -> np.ndarray:
        """J0_dot(q, qd) qd, the tool acceleration at qdd = 0 (world frame): (6,) or (N, 6)."""
        return self._kernels.jdot_qd(q, qd, self._base, self._tool)

    def with_payload(self, mass, com, inertia=None) -> "Robot":
        """A copy of this robot carrying a rigid payload fixed to the tool.

        ``com`` (3,) is in the tool frame (m); ``inertia`` (3, 3) about the payload's centre of
        mass, tool axes (kg m^2), a point mass if omitted.
        """
        other = copy.copy(self)
        other._parameters = add_payload(self.parameters, self._tool, mass, com, inertia).reshape(-1)
        other._select_kernels()
        return other

    def load_parameters(self, path) -> None:
        """Replace the dynamic parameters by those of a parameter file (see
        :func:`kr16_models.parameters.load`)."""
        self._parameters = load_parameters(path, self.n).reshape(-1)
        self._select_kernels()

    # Dynamics ---------------------------------------------------------------------------
    def inertia(self, q) -> np.ndarray:
        """Inertia matrix M(q) (rotor inertias on the diagonal): (n, n) or (N, n, n)."""
        return self._kernels.inertia(q, self._parameters)

    def coriolis(self, q, qd) -> np.ndarray:
        """Coriolis/centrifugal matrix C(q, qd) (Christoffel symbols): (n, n) or (N, n, n)."""
        return self._kernels.coriolis(q, qd, self._parameters)

    def gravload(self, q) -> np.ndarray:
        """Gravity torques Q(q): (n,) or (N, n)."""
        return self._kernels.gravload(q, self._parameters, self._gravity0)

    def friction(self, qd) -> np.ndarray:
        """Friction torques Fc sign(qd) + Fv qd: (n,) or (N, n)."""
        return self._kernels.friction(qd, self._parameters)

    def rne(self, q, qd, qdd, f_ext=None) -> np.ndarray:
        """Inverse dynamics tau = M qdd + C qd + Q + friction - J0^T f_ext (Newton-Euler).

        ``f_ext``: wrench (fx, fy, fz, mx, my, mz) applied by the environment on the tool, in
        the world frame, moment about the tool point; (6,) or (N, 6); zero by default.
        """
        return self._kernels.rne(q, qd, qdd, f_ext, self._parameters, self._gravity0,
                                 self._base, self._tool)

    def accel(self, q, qd, tau, f_ext=None) -> np.ndarray:
        """Forward dynamics qdd = M^-1 (tau - C qd - Q - friction + J0^T f_ext): (n,) or (N, n).

        For a batch, a state whose accelerations are not finite (M(q) not positive definite,
        from non-physical parameters, or an intermediate that overflowed, from velocities or
        torques too large for double precision) gets NaN accelerations; for one state it
        raises ValueError saying which of the two it is.
        """
        try:
            if "accel" in self._specialised:
                return self._kernels.accel_nominal(q, qd, tau, f_ext)
            return self._kernels.accel(q, qd, tau, f_ext, self._parameters, self._gravity0,
                                       self._base, self._tool)
        except ValueError as error:
            if not str(error).startswith("accel: M(q)"):
                raise
            self._diagnose_accel(q, qd, tau, f_ext)
            raise

    def _diagnose_accel(self, q, qd, tau, f_ext):
        """The kernel found no finite qdd for one state: if M(q) is positive definite, say
        that an intermediate overflowed instead of blaming M."""
        M = self.inertia(q)
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            return
        largest = {name: float(np.max(np.abs(value))) for name, value in
                   (("qd", qd), ("tau", tau), ("f_ext", np.zeros(6) if f_ext is None else f_ext))}
        raise ValueError("accel: the accelerations overflow to a non-finite value at this state "
                         "(M(q) is positive definite; largest |qd| "
                         f"{largest['qd']:.3g}, |tau| {largest['tau']:.3g}, |f_ext| "
                         f"{largest['f_ext']:.3g}: too large for double precision)") from None

    def regressor(self, q, qd, qdd) -> np.ndarray:
        """Regressor Y(q, qd, qdd), tau = Y @ parameters.ravel(): (n, 13n) or (N, n, 13n)."""
        return self._kernels.regressor(q, qd, qdd, self._gravity0)

    def energy(self, q, qd) -> np.ndarray:
        """(kinetic, potential) energy in J: (2,) or (N, 2)."""
        return self._kernels.energy(q, qd, self._parameters, self._gravity0)

    # Inverse kinematics -----------------------------------------------------------------
    def ikine(self, T, q_ref=None):
        """The valid solution of ``fkine(q) = T`` nearest ``q_ref`` (closed form, within the
        joint limits; the numeric solver for an arm without one): an
        :class:`~kr16_models.ikine.IKSolution` ``(q, success, status, configuration)``; T is
        (4, 4) or (N, 4, 4). See :func:`kr16_models.ikine.ikine`."""
        return _inverse_kinematics.ikine(self, T, q_ref)

    def ikine_all(self, T, q_ref=None):
        """Every closed-form solution within the joint limits: ``(solutions, valid,
        configuration)``, (8, n), (8,), (8,) or with a leading N. See
        :func:`kr16_models.ikine.ikine_all`."""
        return _inverse_kinematics.ikine_all(self, T, q_ref)

    def ikine_lm(self, T, q0=None):
        """Numeric inverse kinematics (Levenberg-Marquardt on the compiled Jacobian, within
        the joint limits) from ``q0``. See :func:`kr16_models.ikine_numeric.ikine_lm`."""
        return _numeric_inverse_kinematics.ikine_lm(self, T, q0)

    # Export ------------------------------------------------------------------------------
    def to_urdf(self) -> str:
        """URDF text of the robot's kinematics, limits and current parameters, base and tool;
        its first comment says what URDF cannot hold (rotor inertia, Coulomb friction,
        acceleration limits, DH frames and axis signs). See :func:`kr16_models.urdf.to_urdf`."""
        from .urdf import to_urdf

        return to_urdf(self.model, self.parameters, self.base, self.tool)

    def __repr__(self) -> str:
        kinematics = ("joint chain" if self.model.convention == "chain"
                      else f"{self.model.convention} DH")
        return f"<Robot {self.name}: {self.model.title}, {self.n} joints, {kinematics}>"


class KR16(Robot):
    """The KUKA KR 16-2 (default robot; geometry of the ROS-Industrial description)."""

    def __init__(self):
        super().__init__("kr16")


class KR16ArcHW(Robot):
    """The KUKA KR 16 arc HW (the study's variant: data-sheet limits and speeds)."""

    def __init__(self):
        super().__init__("kr16_arc_hw")
