"""The numeric description of a serial arm, as the runtime sees it.

A :class:`RobotModel` holds what the generator emitted beside the kernels of one robot (its DH
table, limits, speeds, base and tool poses, gravity and default dynamic parameters). It is plain
numpy data: the numeric reference, the Pinocchio bridge and the Python API all read it, and none
of them needs SymPy or the description file.

Conventions
-----------
* ``convention`` is ``"standard"`` (distal: ``T = Rz(theta) Tz(d) Tx(a) Rx(alpha)``) or
  ``"modified"`` (Khalil-Kleinfinger / Craig, proximal: ``T = Rx(alpha) Tx(a) Rz(theta) Tz(d)``;
  row ``i`` then holds ``alpha_(i-1)`` and ``a_(i-1)``).
* ``convention`` ``"chain"`` (a description in the chain form, a URDF import): joint ``i`` has a
  constant ``origin`` (its pose in link frame ``i-1``) and a unit ``axis`` in its own frame;
  ``T = origin @ X(q)`` with ``X`` a rotation by ``q`` about (or a translation by ``q`` along)
  the axis. The DH arrays are then NaN and ``sign`` is 1. Link frames are the joint frames.
* Joint values ``q`` are the controller's axis values. For a revolute joint the DH angle is
  ``theta_i + sign_i * q_i``; for a prismatic joint the DH offset is ``d_i + sign_i * q_i``.
* Poses are reported in the world frame: ``T_world_tool = base @ T_0_n(q) @ tool``; ``gravity``
  is given in the world frame.
* Dynamic parameters of link ``j`` are expressed in DH frame ``j`` about its origin, in the order
  of :data:`PARAMETER_NAMES` (Khalil and Dombre's standard parameters, then rotor inertia and
  friction); the tensor entries are ``XX = sum m (y^2 + z^2)``, ``XY = -sum m x y`` and so on.
* Friction of joint ``j`` is ``Fc_pos H(qd) - Fc_neg H(-qd) + Fv qd`` with ``H(x) = 1`` for
  ``x > 0`` and 0 otherwise: Coulomb magnitudes (>= 0) for each direction of motion, zero at
  rest; ``Fc_pos = Fc_neg = Fc`` gives ``Fc sign(qd)``. It is the torque the drive supplies
  against friction (the term of ``rne``), the negative of roboticstoolbox's ``Link.friction``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

#: Standard dynamic parameters of one link, in the order used throughout the project: the
#: columns of a parameter set, the fields of a description's ``[[links]]`` table.
PARAMETER_NAMES = ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "M", "Ia",
                   "Fc_pos", "Fc_neg", "Fv")
PARAMETERS_PER_LINK = len(PARAMETER_NAMES)
#: The same parameters as the stems of their symbols (``Fcp2`` is ``Fc_pos`` of link 2): the
#: names in the C kernels, the equations (printed ``Fc^{+}_{2}``, ``Fc^{-}_{2}``) and the
#: base parameters (:func:`kr16_models.identification.parameter_names`).
PARAMETER_SYMBOLS = ("XX", "XY", "XZ", "YY", "YZ", "ZZ", "MX", "MY", "MZ", "M", "Ia",
                     "Fcp", "Fcn", "Fv")


def _array(values, shape, name):
    array = np.array(values, dtype=float)
    if array.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {array.shape}")
    return array


@dataclass(frozen=True, eq=False)
class RobotModel:
    """Numeric data of one serial arm (see the module docstring for the conventions).

    Attributes
    ----------
    name, title : str
        Identifier (``"kr16"``) and human name (``"KUKA KR 16-2"``).
    convention : str
        ``"standard"`` or ``"modified"`` DH, or ``"chain"``.
    joint_names : tuple of str, length n
    joint_types : tuple of str, length n
        ``"revolute"`` or ``"prismatic"``.
    a, alpha, d, theta, sign : ndarray, shape (n,)
        DH rows (m, rad) and the axis sign.
    q_min, q_max : ndarray, shape (n,)
        Joint limits (rad or m); ``-inf``/``inf`` for an endless joint.
    qd_max, qdd_max : ndarray, shape (n,)
        Maximum speed (rad/s or m/s) and acceleration (rad/s^2 or m/s^2); NaN where the
        description gives none (they are optional).
    base, tool : ndarray, shape (4, 4)
        World-to-frame-0 and frame-n-to-tool transforms.
    gravity : ndarray, shape (3,)
        Gravity acceleration in the world frame (m/s^2).
    parameters : ndarray, shape (n, 14)
        Default dynamic parameters, one row per link, columns :data:`PARAMETER_NAMES`.
    gear_ratio : ndarray, shape (n,)
    sources : dict
        Where the numbers come from, as stated in the description.
    inverse_kinematics : str
        Which inverse kinematics the generator found: ``"closed form (spherical wrist)"``,
        ``"closed form (UR family)"`` (an ``ikine`` kernel was generated) or ``"numeric only"``.
    inverse_kinematics_reason : str
        Why, in a sentence (the recogniser's verdict, as the generation log printed it).
    snapped_angles : tuple of dict
        The angles whose written digits were taken as a multiple of 15 degrees: ``field``,
        ``written`` and ``value`` (as in the manifest).
    origins : ndarray, shape (n, 4, 4), or None
        Chain form: the pose of each joint frame in the previous link frame at ``q = 0``.
    axes : ndarray, shape (n, 3), or None
        Chain form: each joint's unit axis in its own frame.
    """

    name: str
    title: str
    convention: str
    joint_names: tuple
    joint_types: tuple
    a: np.ndarray
    alpha: np.ndarray
    d: np.ndarray
    theta: np.ndarray
    sign: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    qdd_max: np.ndarray
    base: np.ndarray
    tool: np.ndarray
    gravity: np.ndarray
    parameters: np.ndarray
    gear_ratio: np.ndarray
    sources: dict = field(default_factory=dict)
    inverse_kinematics: str = "numeric only"
    inverse_kinematics_reason: str = ""
    snapped_angles: tuple = ()
    origins: np.ndarray | None = None
    axes: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_types)

    @property
    def endless(self) -> np.ndarray:
        """Boolean mask of the joints without mechanical stops."""
        return ~(np.isfinite(self.q_min) & np.isfinite(self.q_max))

    @classmethod
    def from_metadata(cls, metadata) -> "RobotModel":
        """Build from the metadata the generator emits (a dict or its JSON text)."""
        if isinstance(metadata, str):
            try:
                metadata = json.loads(metadata)
            except json.JSONDecodeError as error:
                raise ValueError(f"metadata: not JSON ({error})") from None
        if not isinstance(metadata, dict):
            raise TypeError(f"metadata: expected the generator's metadata (a dict or its JSON "
                            f"text), got {type(metadata).__name__}")
        missing = [key for key in ("name", "title", "convention", "joints", "links", "base",
                                   "tool", "gravity") if key not in metadata]
        if missing:
            raise ValueError(f"metadata: missing {', '.join(missing)}")
        joints = metadata["joints"]
        n = len(joints)

        def column(key):
            return _array([j[key] if j[key] is not None else np.nan for j in joints], (n,), key)

        q_min = np.array([-np.inf if j["q_min"] is None else j["q_min"] for j in joints])
        q_max = np.array([np.inf if j["q_max"] is None else j["q_max"] for j in joints])
        links = metadata["links"]
        parameters = _array([[link[p] for p in PARAMETER_NAMES] for link in links],
                            (n, PARAMETERS_PER_LINK), "parameters")
        return cls(
            name=metadata["name"],
            title=metadata["title"],
            convention=metadata["convention"],
            joint_names=tuple(j["name"] for j in joints),
            joint_types=tuple(j["type"] for j in joints),
            a=column("a"), alpha=column("alpha"), d=column("d"), theta=column("theta"),
            sign=column("sign"),
            q_min=q_min, q_max=q_max,
            qd_max=column("max_speed"), qdd_max=column("max_accel"),
            base=_array(metadata["base"], (4, 4), "base"),
            tool=_array(metadata["tool"], (4, 4), "tool"),
            gravity=_array(metadata["gravity"], (3,), "gravity"),
            parameters=parameters,
            gear_ratio=_array([link["gear_ratio"] for link in links], (n,), "gear_ratio"),
            sources=dict(metadata.get("sources", {})),
            inverse_kinematics=metadata.get("inverse_kinematics", {}).get("kind", "numeric only"),
            inverse_kinematics_reason=metadata.get("inverse_kinematics", {}).get("reason", ""),
            snapped_angles=tuple(metadata.get("snapped_angles", ())),
            origins=(_array([j["origin"] for j in joints], (n, 4, 4), "origin")
                     if metadata["convention"] == "chain" else None),
            axes=(_array([j["axis"] for j in joints], (n, 3), "axis")
                  if metadata["convention"] == "chain" else None),
        )
