"""Base (identifiable) parameters and least-squares identification.

The model is linear in the standard parameters, tau = Y(q, qd, qdd) pi. Some columns of Y are
zero or linear combinations of others for every motion, so only the base parameters
beta = pi_b + K pi_d can be identified. They are found numerically, as in Gautier's method, from
Y stacked over random states: the independent columns b, taken in the standard order, and the
dependent columns d = b K.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import validation
from .model import PARAMETER_SYMBOLS, PARAMETERS_PER_LINK


#: Regrouping coefficients at most this large are rounding left-overs of a zero.
REGROUPING_THRESHOLD = 1e-9


@dataclass(frozen=True)
class BaseParameters:
    """The regrouping pi -> beta = pi[independent] + K pi[dependent].

    Attributes
    ----------
    names : tuple of str
        Names of the standard parameters, the symbols of the kernels (``XX1 .. Ia1, Fcp1,
        Fcn1, Fv1, XX2 ..``: ``Fcp``, ``Fcn`` stand for ``Fc_pos``, ``Fc_neg``).
    independent, dependent : ndarray of int
        Indices of the base and regrouped standard parameters (the zero columns, which nothing
        identifies, are among the dependent ones with a zero row in K... and a zero column).
    K : ndarray, shape (r, 14n - r)
    """

    names: tuple
    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray

    @property
    def rank(self) -> int:
        return len(self.independent)

    def project(self, parameters) -> np.ndarray:
        """Base parameters beta (r,) of a standard parameter set ((n, 14) or (14n,))."""
        pi = np.asarray(validation.array(parameters, "parameters")).ravel()
        if pi.size != len(self.names):
            raise ValueError(f"parameters: expected {len(self.names)} numbers, got shape "
                             f"{np.shape(parameters)}")
        return pi[self.independent] + self.K @ pi[self.dependent]

    def reduce(self, Y) -> np.ndarray:
        """The base regressor: the independent columns of Y, (..., n, r)."""
        Y = validation.array(Y, "Y")
        if Y.ndim < 1 or Y.shape[-1] != len(self.names):
            raise ValueError(f"Y: expected shape (..., {len(self.names)}), got {Y.shape}")
        return Y[..., self.independent]

    def regrouped(self, row: int, threshold: float = REGROUPING_THRESHOLD) -> list:
        """``[(coefficient, name), ...]``: the standard parameters regrouped into base
        parameter ``row``, beyond its own (coefficients above ``threshold`` in size)."""
        row = validation.integer(row, "row", minimum=0, maximum=self.rank - 1)
        threshold = validation.real(threshold, "threshold", minimum=0.0)
        return [(float(k), self.names[dependent])
                for k, dependent in zip(self.K[row], self.dependent) if abs(k) > threshold]

    def describe(self, threshold: float = REGROUPING_THRESHOLD) -> list:
        """One line per base parameter: ``ZZ2R = ZZ2 + Ia2 - 0.4624 M2 ...``."""
        threshold = validation.real(threshold, "threshold", minimum=0.0)
        lines = []
        for row, index in enumerate(self.independent):
            terms = [self.names[index]]
            for k, name in self.regrouped(row, threshold):
                factor = "" if abs(abs(k) - 1) <= threshold else f"{abs(k):.6g} "
                terms.append(f"{'-' if k < 0 else '+'} {factor}{name}")
            suffix = "R" if len(terms) > 1 else ""
            lines.append(f"{self.names[index]}{suffix} = {' '.join(terms)}")
        return lines


#: Most joints :func:`parameter_names` names: far beyond any arm (the generator takes 8), a
#: bound so that a wrong ``n`` is refused instead of filling the memory with names.
MAX_NAMED_JOINTS = 1000


def parameter_names(n: int) -> tuple:
    """``XX1 .. Fv1, XX2 ..``: the standard parameters of an n-joint arm by the names of their
    symbols (:data:`~kr16_models.model.PARAMETER_SYMBOLS`), in the order of the vector."""
    n = validation.integer(n, "n", minimum=1, maximum=MAX_NAMED_JOINTS)
    return tuple(f"{stem}{j}" for j in range(1, n + 1) for stem in PARAMETER_SYMBOLS)


def regroup(W, names, tolerance: float = 1e-8) -> BaseParameters:
    """The base parameters of the stacked observation matrix ``W`` (rows: torques, columns: the
    standard parameters ``names`` in their standard order).

    The columns are taken in the standard order and a column is kept when it is not a linear
    combination of the ones kept before it (relative residual above ``tolerance``), so the
    parameters of link j are regrouped onto link j - 1 and, within a link, YY, MZ and M onto the
    ones before them, as in Khalil and Dombre's rules. The choice depends on nothing but the rank
    decisions, which are far from the tolerance, so the generator (from the symbolic regressor)
    and the runtime (from the compiled one) find the same regrouping.
    """
    W = np.asarray(validation.array(W, "W", [(None, len(names))]))
    tolerance = validation.real(tolerance, "tolerance", positive=True, maximum=0.5)
    if W.shape[0] < W.shape[1]:
        raise ValueError(f"W: expected at least as many rows as the {W.shape[1]} parameters "
                         f"(else the rank is bounded by the rows), got {W.shape[0]}")
    norms = np.linalg.norm(W, axis=0)
    basis = np.zeros((W.shape[0], 0))
    independent = []
    for column in np.flatnonzero(norms > tolerance * norms.max()):
        w = W[:, column] / norms[column]
        for _ in range(2):  # Gram-Schmidt, twice for orthogonality to round-off
            w = w - basis @ (basis.T @ w)
        residual = np.linalg.norm(w)
        if residual > tolerance:
            independent.append(column)
            basis = np.column_stack([basis, w / residual])
    independent = np.array(independent, dtype=int)
    dependent = np.setdiff1d(np.arange(len(names)), independent)
    # W[:, dependent] = W[:, independent] K exactly, so beta = pi_b + K pi_d.
    K, *_ = np.linalg.lstsq(W[:, independent] / norms[independent],
                            W[:, dependent], rcond=None)
    K = K / norms[independent][:, None]
    return BaseParameters(tuple(names), independent, dependent, K)


def _scales(robot):
    """``(qd_max, qdd_max)`` of ``robot`` with each limit its description leaves out (a URDF
    has no acceleration limits) as 1, a unit scale: the regrouping does not depend on the
    scale of the states."""
    return tuple(np.where(np.isfinite(v), v, 1.0) for v in (robot.model.qd_max,
                                                             robot.model.qdd_max))


def observation_states(q_min, q_max, qd_max, qdd_max, samples: int = 400, rng=0):
    """Random (q, qd, qdd), (samples, n) each, within the limits (endless joints in
    [-pi, pi]): the states on which the regrouping is found. Speed and acceleration limits
    must be given (:func:`_scales` makes those a description leaves out unit scales)."""
    samples = validation.integer(samples, "samples", minimum=1)
    q_min = np.asarray(validation.array(q_min, "q_min", [(None,)], finite=False))
    n = q_min.size
    q_max = np.asarray(validation.array(q_max, "q_max", [(n,)], finite=False))
    for bound, name in ((q_min, "q_min"), (q_max, "q_max")):
        if np.any(np.isnan(bound)):
            raise ValueError(f"{name}: expected numbers or +-inf (endless), got nan")
    validation.result_size(samples, 3 * 8 * n, "samples", "the observation states")
    qd_max, qdd_max = (np.asarray(validation.vector(v, n, name))
                       for v, name in ((qd_max, "qd_max"), (qdd_max, "qdd_max")))
    rng = np.random.default_rng(rng)
    low, high = (np.nan_to_num(np.asarray(bound, dtype=float), nan=value, posinf=np.pi,
                               neginf=-np.pi) for bound, value in ((q_min, -np.pi), (q_max, np.pi)))
    shape = (samples, len(low))
    q = rng.uniform(low, high, shape)
    qd = rng.uniform(-1, 1, shape) * np.asarray(qd_max)
    qdd = rng.uniform(-1, 1, shape) * np.asarray(qdd_max)
    return q, qd, qdd


def base_parameters(robot, samples: int = 400, rng=0, tolerance: float = 1e-8) -> BaseParameters:
    """Find the base parameters of ``robot`` from its regressor on random states.

    Parameters
    ----------
    robot : Robot
    samples : int
        Random states; their n torques each must at least match the 14 n standard parameters
        (``samples >= 14``), so that the rank found is the model's and not the number of rows.
    rng : seed or numpy Generator
    tolerance : float
        Relative residual below which a column counts as dependent, in (0, 0.5].
    """
    validation.robot(robot)
    samples = validation.integer(samples, "samples", minimum=PARAMETERS_PER_LINK)
    validation.result_size(samples, 8 * robot.n * PARAMETERS_PER_LINK * robot.n, "samples",
                           "the stacked regressor")
    q, qd, qdd = observation_states(robot.q_min, robot.q_max, *_scales(robot), samples, rng)
    W = robot.regressor(q, qd, qdd).reshape(-1, PARAMETERS_PER_LINK * robot.n)
    return regroup(W, parameter_names(robot.n), tolerance)


@dataclass(frozen=True)
class Fit:
    """Result of a least-squares identification."""

    base: BaseParameters
    beta: np.ndarray             # estimated base parameters (r,)
    standard_deviation: np.ndarray  # of each estimate (r,), from the residual variance
    residual_rms: float          # N m
    relative_error: float        # |tau - W beta| / |tau|
    condition_number: float      # of the (column-scaled) observation matrix

    def report(self) -> str:
        lines = [f"base parameters: {self.base.rank}", f"residual RMS: {self.residual_rms:.4g} N m",
                 f"relative error: {self.relative_error:.3%}",
                 f"condition number: {self.condition_number:.4g}"]
        for line, value, sd in zip(self.base.describe(), self.beta, self.standard_deviation):
            lines.append(f"  {value: .6g} +- {sd:.2g}   {line}")
        return "\n".join(lines)


def identify(robot, q, qd, qdd, tau, base: BaseParameters | None = None) -> Fit:
    """Fit the base parameters to measured (or simulated) motion and torques.

    Parameters
    ----------
    q, qd, qdd, tau : array_like, shape (N, n)
        Joint positions, velocities, accelerations and torques (SI).
    base : BaseParameters, optional
        The regrouping; computed from ``robot`` if not given.

    The four arrays must have the same shape (N, n), one row per sample (a transposed tau,
    (n, N), is a ValueError), finite values, and N n > r (the number of base parameters) so
    that the residual variance is defined. A motion that leaves a base parameter unexcited
    (the base regressor loses rank) is a ValueError too.
    """
    validation.robot(robot)
    n = robot.n
    q = np.asarray(validation.batch(q, n, "q"))
    count = q.shape[0]
    qd, qdd, tau = (np.asarray(validation.batch(value, n, name, count, "q"))
                    for value, name in ((qd, "qd"), (qdd, "qdd"), (tau, "tau")))
    if base is None:
        base = base_parameters(robot)
    elif not isinstance(base, BaseParameters) or len(base.names) != PARAMETERS_PER_LINK * n:
        raise TypeError(f"base: expected the BaseParameters of a {n}-joint robot, got "
                        f"{type(base).__name__}")
    if count * n <= base.rank:
        raise ValueError(f"tau: need more than {base.rank // n} samples (N n > {base.rank}) to "
                         f"identify {base.rank} base parameters, got {count}")
    validation.result_size(count, 8 * n * len(base.names), "tau", "the stacked regressor")
    W = base.reduce(robot.regressor(q, qd, qdd)).reshape(-1, base.rank)
    y = tau.reshape(-1)
    scale = np.linalg.norm(W, axis=0)
    if not np.all(scale > 0):
        raise ValueError(f"q, qd, qdd: the motion does not excite base parameter "
                         f"{base.names[base.independent[int(np.argmin(scale))]]}")
    beta_scaled, *_ = np.linalg.lstsq(W / scale, y, rcond=None)
    beta = beta_scaled / scale
    residual = y - W @ beta
    dof = W.shape[0] - base.rank
    variance = residual @ residual / dof
    covariance = variance * np.linalg.inv(W.T @ W)
    singular = np.linalg.svd(W / scale, compute_uv=False)
    if not singular[-1] > singular[0] * W.shape[0] * np.finfo(float).eps:
        raise ValueError("q, qd, qdd: the motion does not excite every base parameter (the "
                         f"base regressor is rank deficient, condition number "
                         f"{singular[0] / singular[-1]:.3g})")
    return Fit(base, beta, np.sqrt(np.diag(covariance)),
               float(np.sqrt(np.mean(residual ** 2))),
               float(np.linalg.norm(residual) / np.linalg.norm(y)),
               float(singular[0] / singular[-1]))
