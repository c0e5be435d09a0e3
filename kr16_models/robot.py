"""The numpy API over one robot's compiled kernels.

Every method takes one state (shape ``(n,)``) or a batch (shape ``(N, n)``) and returns full
float64 arrays: ``shape`` for one state, ``(N,) + shape`` for a batch; a method returning one
array also takes ``out=``, an array of exactly that shape (float64, C order, writeable, sharing
no memory with an input) that the result is written into and that is returned. Inputs are
checked once, in the compiled wrapper, with errors that name the argument and the shape received. Joint values
are the controller's axis values (KUKA A1..A6 in radians for the KR16).
"""

from __future__ import annotations

import copy
import importlib
import importlib.util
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

    Notes
    -----
    ``Robot(name)`` imports the shipped robot of that name (``kr16_models._<name>``); a name
    that no shipped robot has is looked up in the per-user cache (:mod:`kr16_models.cache`):
    the most recently built arm of that name that this interpreter can import, as
    :meth:`from_description` or ``kr16-models build`` left it. A shipped robot always wins, so
    an arm of one's own named ``kr16`` is loaded by :meth:`from_description` only.

    Robots pickle and deep-copy with their run-time state (parameters, payload, gravity, base,
    tool): a shipped robot by name; an arm of one's own with its description's text, so a
    process on another machine builds it into its own cache.

    The kernels take the parameters, gravity, base and tool at run time; while the robot keeps
    the description's values, its methods are the faster kernels generated with those values
    compiled in (see :attr:`specialised`). Both give the same results to rounding.
    """

    def __init__(self, name: str = DEFAULT_ROBOT):
        self._attach(*_find_kernels(name))

    def _attach(self, kernels, source):
        """Set up the robot on a compiled module; ``source`` says where the module comes from
        (what pickling carries: see :meth:`__reduce__`)."""
        self._kernels, self._source = kernels, source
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

    #: The methods that are a call of one kernel with the robot's constants: {method: kernel}.
    _KERNEL_METHODS = {name: name for name in (
        "fkine", "link_frames", "pose_rpy", "jacob0", "jacobe", "jacob_analytic", "jdot_qd",
        "inertia", "coriolis", "gravload", "rne", "accel", "regressor", "energy")}
    # The method says whose friction it is (see friction_torque); the kernel keeps its name.
    _KERNEL_METHODS["friction_torque"] = "friction"

    def _select_kernels(self):
        """After any change of the parameters, base, tool or gravity.

        Each kernel method is set on the instance as a compiled function taking the method's
        arguments (and ``out=``), so that no Python function sits between the caller and the
        kernel. A model whose kernel has a variant specialised on the description's constants
        (``<model>_nominal``, with them compiled in) uses it while the robot keeps the
        constants it compiled in (parameters, gravity in frame 0, base, tool); otherwise the
        method of a ``Bound`` object holding the robot's current constants (checked once, here)
        calls the general kernel. The class's methods document them and call the general
        kernels where a module has no ``Bound``.
        """
        current = {"parameters": self._parameters, "gravity": self._gravity0,
                   "base": self._base, "tool": self._tool}
        kept = {name for name, value in current.items()
                if np.array_equal(value, self._nominal[name])}
        self._specialised = frozenset(model for model, constants in self._constants_of.items()
                                      if kept.issuperset(constants))
        bound_class = getattr(self._kernels, "Bound", None)
        self._bound = None if bound_class is None else bound_class(**current)
        for method, model in self._KERNEL_METHODS.items():
            if model in self._specialised:
                self.__dict__[method] = getattr(self._kernels, f"{model}_nominal")
            elif hasattr(self._bound, model):
                self.__dict__[method] = getattr(self._bound, model)
            else:
                self.__dict__.pop(method, None)
        # The inverse kinematics bound to the old base and tool, if made: made again on use.
        self.__dict__.pop("ikine", None)
        self.__dict__.pop("ikine_all", None)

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
        """Maximum joint speeds (rad/s or m/s), shape (n,). Speed limits are optional in a
        description: ValueError naming the joints if it gives none for some (a method that
        needs them, such as a time-optimal trajectory, fails with that message)."""
        return self._limit(self.model.qd_max, "qd_max", "max_speed_deg_s / max_speed_m_s")

    @property
    def qdd_max(self) -> np.ndarray:
        """Maximum joint accelerations (rad/s^2 or m/s^2), shape (n,); optional like
        :attr:`qd_max`."""
        return self._limit(self.model.qdd_max, "qdd_max", "max_accel_deg_s2 / max_accel_m_s2")

    def _limit(self, values, name, fields) -> np.ndarray:
        missing = [joint for joint, value in zip(self.model.joint_names, values)
                   if not np.isfinite(value)]
        if missing:
            raise ValueError(f"{name}: robot {self.name} has no such limit for joint(s) "
                             f"{', '.join(missing)}; give {fields} in its description")
        return values.copy()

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
        rng = validation.random_generator(rng, "rng")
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
        """Dynamic parameters, shape (n, 14), columns :data:`PARAMETER_NAMES`; settable with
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
    def fkine(self, q, *, out=None) -> np.ndarray:
        """World pose of the tool, ``base . 0T_n(q) . tool``: (4, 4) or (N, 4, 4)."""
        return self._kernels.fkine(q, self._base, self._tool, out=out)

    def link_frames(self, q, *, out=None) -> np.ndarray:
        """World poses of the DH frames 1..n: (n, 4, 4) or (N, n, 4, 4)."""
        return self._kernels.link_frames(q, self._base, out=out)

    def pose_rpy(self, q, *, out=None) -> np.ndarray:
        """Operational coordinates (x, y, z, roll, pitch, yaw), R = Rz(yaw) Ry(pitch) Rx(roll):
        (6,) or (N, 6); at pitch = +-pi/2, roll is 0."""
        return self._kernels.pose_rpy(q, self._base, self._tool, out=out)

    def jacob0(self, q, *, out=None) -> np.ndarray:
        """Geometric Jacobian in the world frame, rows (v, w) of the tool: (6, n) or (N, 6, n)."""
        return self._kernels.jacob0(q, self._base, self._tool, out=out)

    def jacobe(self, q, *, out=None) -> np.ndarray:
        """Geometric Jacobian in the tool frame: (6, n) or (N, 6, n)."""
        return self._kernels.jacobe(q, self._tool, out=out)

    def jacob_analytic(self, q, *, out=None) -> np.ndarray:
        """Analytic Jacobian of (x, y, z, roll, pitch, yaw): (6, n) or (N, 6, n)."""
        return self._kernels.jacob_analytic(q, self._base, self._tool, out=out)

    def jdot_qd(self, q, qd, *, out=None) -> np.ndarray:
        """J0_dot(q, qd) qd, the tool acceleration at qdd = 0 (world frame): (6,) or (N, 6)."""
        return self._kernels.jdot_qd(q, qd, self._base, self._tool, out=out)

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
    def inertia(self, q, *, out=None) -> np.ndarray:
        """Inertia matrix M(q) (rotor inertias on the diagonal): (n, n) or (N, n, n)."""
        return self._kernels.inertia(q, self._parameters, out=out)

    def coriolis(self, q, qd, *, out=None) -> np.ndarray:
        """Coriolis/centrifugal matrix C(q, qd) (Christoffel symbols): (n, n) or (N, n, n)."""
        return self._kernels.coriolis(q, qd, self._parameters, out=out)

    def gravload(self, q, *, out=None) -> np.ndarray:
        """Gravity torques Q(q): (n,) or (N, n)."""
        return self._kernels.gravload(q, self._parameters, self._gravity0, out=out)

    def friction_torque(self, qd, *, out=None) -> np.ndarray:
        """Torque the drives supply against friction, ``Fc_pos H(qd) - Fc_neg H(-qd) + Fv qd``:
        (n,) or (N, n).

        ``H(x)`` is 1 for ``x > 0`` and 0 otherwise, so the Coulomb part is ``+Fc_pos`` while a
        joint moves in the positive direction, ``-Fc_neg`` while it moves in the negative one
        and 0 at rest; with ``Fc_pos = Fc_neg = Fc`` it is ``Fc sign(qd)``. The result has the
        sign of ``qd``: it is the term that enters the inverse dynamics with a plus sign,
        ``rne = M qdd + C qd + Q + friction_torque(qd)``.

        roboticstoolbox's ``friction(qd)`` is the torque friction applies *to* the joint, the
        negative of this one: ``friction_torque(qd)[j] == -links[j].friction(qd[j])`` for the
        same parameters (its ``Tc = [Tc+, Tc-]`` at the motor are ``Fc_pos = |G| Tc+`` and
        ``Fc_neg = -|G| Tc-`` here). The different name keeps a roboticstoolbox habit
        (``robot.friction``) from silently getting the opposite sign.

        Parameters
        ----------
        qd : array_like, shape (n,) or (N, n)
            Joint velocities (rad/s or m/s).
        out : ndarray, optional
            Where to write the result, of the result's shape.

        Returns
        -------
        ndarray, shape (n,) or (N, n)
            Friction torques (N m) or forces (N).
        """
        return self._kernels.friction(qd, self._parameters, out=out)

    def rne(self, q, qd, qdd, f_ext=None, *, out=None) -> np.ndarray:
        """Inverse dynamics tau = M qdd + C qd + Q + friction_torque - J0^T f_ext (Newton-Euler).

        ``f_ext``: wrench (fx, fy, fz, mx, my, mz) applied by the environment on the tool, in
        the world frame, moment about the tool point; (6,) or (N, 6); zero by default.
        """
        return self._kernels.rne(q, qd, qdd, f_ext, self._parameters, self._gravity0,
                                 self._base, self._tool, out=out)

    def accel(self, q, qd, tau, f_ext=None, *, out=None) -> np.ndarray:
        """Forward dynamics qdd = M^-1 (tau - C qd - Q - friction_torque + J0^T f_ext): (n,) or
        (N, n).

        For a batch, a state whose accelerations are not finite (M(q) not positive definite,
        from non-physical parameters, or an intermediate that overflowed, from velocities or
        torques too large for double precision) gets NaN accelerations; for one state it
        raises ValueError saying which of the two it is.
        """
        return self._kernels.accel(q, qd, tau, f_ext, self._parameters, self._gravity0,
                                   self._base, self._tool, out=out)

    def regressor(self, q, qd, qdd, *, out=None) -> np.ndarray:
        """Regressor Y(q, qd, qdd), tau = Y @ parameters.ravel(): (n, 14n) or (N, n, 14n)."""
        return self._kernels.regressor(q, qd, qdd, self._gravity0, out=out)

    def energy(self, q, qd, *, out=None) -> np.ndarray:
        """(kinetic, potential) energy in J: (2,) or (N, 2)."""
        return self._kernels.energy(q, qd, self._parameters, self._gravity0, out=out)

    # Inverse kinematics -----------------------------------------------------------------
    def ikine(self, T, q_ref=None):
        """The valid solution of ``fkine(q) = T`` nearest ``q_ref`` (closed form, within the
        joint limits; the numeric solver for an arm without one): an
        :class:`~kr16_models.ikine.IKSolution` ``(q, success, status, configuration)``; T is
        (4, 4) or (N, 4, 4). See :func:`kr16_models.ikine.ikine`."""
        bound = self._bound_ikine()
        if bound is None:
            return _inverse_kinematics.ikine(self, T, q_ref)
        return bound.solution(T, q_ref)

    def ikine_all(self, T, q_ref=None):
        """Every closed-form solution within the joint limits: ``(solutions, valid,
        configuration)``, (8, n), (8,), (8,) or with a leading N. See
        :func:`kr16_models.ikine.ikine_all`."""
        bound = self._bound_ikine()
        if bound is None:
            return _inverse_kinematics.ikine_all(self, T, q_ref)  # says there is no closed form
        return bound.all(T, q_ref)

    def _bound_ikine(self):
        """The closed-form solver bound to the current base and tool
        (``kr16_models.ikine._bound``; None for an arm without one). Made on the first
        call of ``ikine`` or ``ikine_all``, and set on the instance as those two methods (where
        the class keeps Robot's), so that the next calls run compiled code only, as the kernel
        methods do; :meth:`_select_kernels` drops them when a constant changes."""
        bound = _inverse_kinematics._bound(self)
        if bound is not None:
            if type(self).ikine is Robot.ikine:
                self.__dict__["ikine"] = bound.solution
            if type(self).ikine_all is Robot.ikine_all:
                self.__dict__["ikine_all"] = bound.all
        return bound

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

    # Arms of one's own, copies and pickling ----------------------------------------------
    @classmethod
    def from_description(cls, path, *, progress: bool = True, **import_options) -> "Robot":
        """The robot of a description file, generated and compiled on first use.

        Parameters
        ----------
        path : str or path-like
            A description: TOML (``docs/description-format.md``) or URDF.
        progress : bool
            Print the steps of a first build (derivation, compilation) to stderr.
        **import_options
            Import options of a URDF (see ``kr16-models import-urdf``); part of the cache key.

        Returns
        -------
        Robot
            The same API as a shipped robot.

        Notes
        -----
        The first call for a description generates its kernels and compiles them into the
        per-user cache (:mod:`kr16_models.cache`: ``$KR16_MODELS_CACHE``, else
        ``~/.cache/kr16-models``), which needs the ``generate`` extra (SymPy, Cython,
        setuptools) and a C compiler; later calls, in any process, import the compiled module,
        which needs only the installed package. Any change of the description's text, of the
        generator, or of the tools that built it builds a new entry beside the old one.
        """
        from . import cache

        progress = validation.flag(progress, "progress")
        description = cache.read_description(path, **import_options)
        kernels, _ = cache.load_description(description, progress, origin=path)
        robot = cls.__new__(cls)
        robot._attach(kernels, description)
        return robot

    #: Attributes made from the compiled module (not carried by pickling, made again).
    #: The inverse kinematics' solver (``_ikine_limits``) is made again on first use.
    _DERIVED = frozenset({"_kernels", "_source", "model", "_nominal", "_constants_of",
                          "_specialised", "_bound", "_ikine_limits", "ikine", "ikine_all",
                          *_KERNEL_METHODS})

    def __reduce__(self):
        """Pickle as where the module comes from (a shipped robot's name, an arm's
        description text, or a cache entry's module name) and the run-time state."""
        state = {key: value for key, value in self.__dict__.items() if key not in self._DERIVED}
        return _restore, (type(self), self._source, state)

    def __copy__(self) -> "Robot":
        other = type(self).__new__(type(self))
        other.__dict__.update(self.__dict__)
        return other

    def __deepcopy__(self, memo) -> "Robot":
        other = type(self).__new__(type(self))
        memo[id(self)] = other
        for key, value in self.__dict__.items():
            if key in ("ikine", "ikine_all"):
                continue  # bound to this robot's base and tool: made again on first use
            # The compiled module and its functions are shared, never copied; so is the Bound
            # (its constants are its own copies, never changed), and the inverse kinematics'
            # solvers (the module's kernels and the joint limits, which never change).
            shared = (key in ("_kernels", "_bound", "_ikine_limits")
                      or key in self._KERNEL_METHODS)
            other.__dict__[key] = value if shared else copy.deepcopy(value, memo)
        return other

    def __repr__(self) -> str:
        kinematics = ("joint chain" if self.model.convention == "chain"
                      else f"{self.model.convention} DH")
        return (f"<Robot {self.name}: {self.model.title}, {self.n} joints, {kinematics}, "
                f"inverse kinematics: {self.model.inverse_kinematics}>")


def _find_kernels(name):
    """The compiled module of the robot ``name`` and its source (see :class:`Robot`): shipped
    first, then the per-user cache."""
    validation.text(name, "name")
    if not name.isidentifier():
        raise ValueError(f"name: expected the name of a robot (an identifier), got {name!r}")
    try:
        return importlib.import_module(f"kr16_models._{name}"), name
    except ModuleNotFoundError:
        pass
    from . import cache

    found = cache.find_built(name)
    if found is None:
        raise ValueError(f"name: no compiled robot named {name!r}; available: "
                         f"{', '.join(available())}; an arm of one's own loads with "
                         "Robot.from_description(path) or after `kr16-models build`")
    kernels, folder = found
    return kernels, cache.description_of(folder) or kernels.__name__


def _kernels_of(source):
    """The compiled module a pickled robot's source names."""
    from . import cache

    if isinstance(source, cache.Description):
        return cache.load_description(source, progress=True)[0]
    if importlib.util.find_spec(f"kr16_models._{source}") is not None:
        return importlib.import_module(f"kr16_models._{source}")
    return cache.import_entry(source)


def _restore(cls, source, state):
    """Unpickle a :class:`Robot`: the module of ``source``, then the run-time state."""
    robot = cls.__new__(cls)
    robot._attach(_kernels_of(source), source)
    robot.__dict__.update(state)
    robot._select_kernels()
    return robot


class KR16(Robot):
    """The KUKA KR 16-2 (default robot; geometry of the ROS-Industrial description)."""

    def __init__(self):
        super().__init__("kr16")


class KR16ArcHW(Robot):
    """The KUKA KR 16 arc HW (the study's variant: data-sheet limits and speeds)."""

    def __init__(self):
        super().__init__("kr16_arc_hw")
