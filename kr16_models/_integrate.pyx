# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True
"""Fixed-step fourth-order Runge-Kutta on a compiled forward-dynamics kernel, in C.

Written once for every robot: a generated module exports its single-state ``accel`` kernel as a
PyCapsule (``CAPSULES["accel"]``), and :func:`rk4` integrates
``qdd = accel(q, qd, tau, f_ext, parameters, gravity, base, tool)`` with the GIL released.
The applied torques are given at the sample times and taken as linear in between (exact for
the piecewise-linear signals a sampled controller or a measurement log gives).
"""

import numpy as np

cimport numpy as cnp
from kr16_models._checks cimport kernel_pointer
from libc.math cimport isfinite

cnp.import_array()

# Returns nonzero where M(q) is not positive definite (qdd is NaN then); _steps checks qdd.
ctypedef int (*accel_kernel)(const double *q, const double *qd, const double *tau,
                             const double *f_ext, const double *parameters,
                             const double *gravity, const double *base, const double *tool,
                             double *qdd) noexcept nogil


cdef Py_ssize_t _steps(accel_kernel accel, Py_ssize_t n, const double *t, Py_ssize_t count,
                       const double *tau, const double *f_ext, const double *parameters,
                       const double *gravity, const double *base, const double *tool,
                       double *Q, double *QD, double *QDD, double *work) noexcept nogil:
    """Fill Q, QD, QDD (count, n) from Q[0], QD[0]; return the first sample whose acceleration
    is not finite, or -1."""
    cdef double *k2q = work
    cdef double *k2v = work + n
    cdef double *k3q = work + 2 * n
    cdef double *k3v = work + 3 * n
    cdef double *k4q = work + 4 * n
    cdef double *k4v = work + 5 * n
    cdef double *x = work + 6 * n
    cdef double *v = work + 7 * n
    cdef double *mid = work + 8 * n
    cdef Py_ssize_t k, i
    cdef double h
    cdef double *q
    cdef double *qd
    cdef double *qdd
    for k in range(count):
        q, qd, qdd = Q + k * n, QD + k * n, QDD + k * n
        accel(q, qd, tau + k * n, f_ext, parameters, gravity, base, tool, qdd)  # k1
        for i in range(n):
            if not isfinite(qdd[i]):
                return k
        if k == count - 1:
            break
        h = t[k + 1] - t[k]
        for i in range(n):
            mid[i] = 0.5 * (tau[k * n + i] + tau[(k + 1) * n + i])
            x[i] = q[i] + 0.5 * h * qd[i]
            v[i] = qd[i] + 0.5 * h * qdd[i]
        accel(x, v, mid, f_ext, parameters, gravity, base, tool, k2v)
        for i in range(n):
            k2q[i] = v[i]
            x[i] = q[i] + 0.5 * h * k2q[i]
            v[i] = qd[i] + 0.5 * h * k2v[i]
        accel(x, v, mid, f_ext, parameters, gravity, base, tool, k3v)
        for i in range(n):
            k3q[i] = v[i]
            x[i] = q[i] + h * k3q[i]
            v[i] = qd[i] + h * k3v[i]
        accel(x, v, tau + (k + 1) * n, f_ext, parameters, gravity, base, tool, k4v)
        for i in range(n):
            k4q[i] = v[i]
            Q[(k + 1) * n + i] = q[i] + h / 6.0 * (qd[i] + 2.0 * k2q[i] + 2.0 * k3q[i] + k4q[i])
            QD[(k + 1) * n + i] = qd[i] + h / 6.0 * (qdd[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i])
    return -1


def rk4(object capsule, q0, qd0, t, tau, f_ext, parameters, gravity, base, tool):
    """Integrate the forward dynamics of ``capsule``'s kernel from (q0, qd0) over the times t.

    Arguments are float64 arrays already checked by the caller
    (:func:`kr16_models.simulation.simulate`): q0, qd0 (n,), t (T,) increasing, tau (T, n),
    f_ext (6,), parameters, gravity (3,), base and tool (16,). Returns (q, qd, qdd), (T, n) each,
    and the first sample whose acceleration is not finite (-1 if none; the rows from there on
    are not integrated).
    """
    cdef double[::1] t_ = np.ascontiguousarray(t, dtype=np.float64)
    cdef double[:, ::1] tau_ = np.ascontiguousarray(tau, dtype=np.float64)
    cdef double[::1] f_ext_ = np.ascontiguousarray(f_ext, dtype=np.float64)
    cdef double[::1] parameters_ = np.ascontiguousarray(parameters, dtype=np.float64)
    cdef double[::1] gravity_ = np.ascontiguousarray(gravity, dtype=np.float64)
    cdef double[::1] base_ = np.ascontiguousarray(base, dtype=np.float64).ravel()
    cdef double[::1] tool_ = np.ascontiguousarray(tool, dtype=np.float64).ravel()
    cdef Py_ssize_t count = t_.shape[0], n = tau_.shape[1]
    # The C below reads every array at the sizes of the kernel's signature: the capsule must be
    # an accel kernel of exactly these sizes, and every array as long as the kernel reads it.
    if count < 1 or tau_.shape[0] != count:
        raise ValueError(f"t, tau: expected T >= 1 times and (T, n) torques, got {count} and "
                         f"{tau_.shape[0]} rows")
    for name, got, wanted in (("q0", np.shape(q0), (n,)), ("qd0", np.shape(qd0), (n,)),
                              ("f_ext", (f_ext_.shape[0],), (6,)),
                              ("gravity", (gravity_.shape[0],), (3,)),
                              ("base", (base_.shape[0],), (16,)), ("tool", (tool_.shape[0],), (16,))):
        if tuple(got) != wanted:
            raise ValueError(f"{name}: expected shape {wanted}, got {tuple(got)}")
    cdef accel_kernel accel = <accel_kernel> kernel_pointer(
        capsule, "accel", [("q", n), ("qd", n), ("tau", n), ("f_ext", 6),
                           ("parameters", parameters_.shape[0]), ("gravity", 3), ("base", 16),
                           ("tool", 16)], [("qdd", n)], "int")
    Q, QD = np.zeros((count, n)), np.zeros((count, n))
    QDD = np.full((count, n), np.nan)
    Q[0], QD[0] = q0, qd0
    cdef double[:, ::1] Q_ = Q, QD_ = QD, QDD_ = QDD
    cdef double[::1] work = np.empty(9 * n)
    cdef Py_ssize_t failed
    with nogil:
        failed = _steps(accel, n, &t_[0], count, &tau_[0, 0], &f_ext_[0], &parameters_[0],
                        &gravity_[0], &base_[0], &tool_[0], &Q_[0, 0], &QD_[0, 0], &QDD_[0, 0],
                        &work[0])
    return Q, QD, QDD, failed
