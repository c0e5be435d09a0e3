# cython: language_level=3, boundscheck=False, wraparound=False, initializedcheck=False, cdivision=True
"""The compiled half of kr16_models.ikine: joint limits, 2 pi representatives, nearest solution.

Hand-written (not generated, the same for every robot): the compiled ``ikine`` kernel returns
every branch with its joint values in (-pi, pi] or so, regardless of the joint limits; this
module moves each revolute joint value by a multiple of 2 pi to the representative nearest the
reference within the limits, drops branches that have none, and picks the nearest branch.
:class:`Solver` calls the kernel itself, through the function pointer its module exports
(``CAPSULES["ikine"]``; for a batch, its batch function in ``BATCH_CAPSULES``, CHUNK poses per
call), into scratch memory, with the GIL released for a batch: one call per request checks
the poses and the reference once and allocates only the results, which keeps the per-call
cost of ``ikine`` low and a batch free of intermediate arrays. :class:`Bound` holds a Solver
with a robot's base and tool: the ``ikine`` and ``ikine_all`` of a Robot once called. The joint
limits of ``all`` move four branches per vector where the CPU has AVX2 (the same values bit for
bit as the scalar code, which runs elsewhere).
"""

import numpy as np

cimport numpy as cnp
from libc.math cimport INFINITY, NAN, ceil, fabs, floor, fmod

from kr16_models._checks cimport (as_matrices, as_states, batch_kernel_pointer, kernel_pointer,
                                  same_count)
from kr16_models.validation import RIGID_TOLERANCE

cnp.import_array()

cdef double TWO_PI = 6.283185307179586
cdef double _INVERSE_TWO_PI = 1.0 / 6.283185307179586
#: A joint value this far (rad or m) beyond a limit is put on the limit (rounding of a pose
#: computed from joint values at a limit), not rejected.
LIMIT_TOLERANCE = 1e-10
cdef double _TOLERANCE = LIMIT_TOLERANCE
#: Bit of the KUKA Status word for A5 <= 0 (spherical-wrist arms: the kernel computes it from
#: the kernel's A5, so it follows A5's representative). The UR family's bits are functions of
#: sines and cosines, the same for every representative.
cdef double _A5_BIT = 4.0
#: A returned solution's FK reproduces the pose within this (m, and per rotation entry).
IK_TOLERANCE = 1e-9
cdef double _IK_TOLERANCE = IK_TOLERANCE
#: An endless joint's reference beyond this (rad) counts modulo 2 pi only: the turns it holds
#: cannot be added to a solution without losing more than IK_TOLERANCE to rounding (a double
#: of this size is spaced 2.3e-10 apart).
ENDLESS_REFERENCE_BOUND = 2.0 ** 20
cdef double _ENDLESS_BOUND = ENDLESS_REFERENCE_BOUND
cdef double _RIGID_TOLERANCE = RIGID_TOLERANCE


cdef inline double _reduced(double angle, double *turns) noexcept nogil:
    """angle - 2 pi k in [-pi, pi], computed exactly (fmod is exact, and so is the one
    subtraction of 2 pi, by Sterbenz's lemma); turns receives the 2 pi k taken off (0 beyond
    ENDLESS_REFERENCE_BOUND, where the reference counts modulo 2 pi only)."""
    cdef double r = fmod(angle, TWO_PI)
    if r > 3.141592653589793:
        r -= TWO_PI
    elif r < -3.141592653589793:
        r += TWO_PI
    turns[0] = angle - r if fabs(angle) <= _ENDLESS_BOUND else 0.0
    return r


cdef inline bint _is_rigid(const double *T) noexcept nogil:
    """The 4x4 row-major T is a rigid transform: R R^T = I within RIGID_TOLERANCE entry-wise,
    det R > 0, last row exactly 0 0 0 1 (the check of the robot's base and tool)."""
    cdef Py_ssize_t i, j
    cdef double dot
    if T[12] != 0.0 or T[13] != 0.0 or T[14] != 0.0 or T[15] != 1.0:
        return False
    for i in range(3):
        for j in range(i, 3):
            dot = T[4 * i] * T[4 * j] + T[4 * i + 1] * T[4 * j + 1] + T[4 * i + 2] * T[4 * j + 2]
            if fabs(dot - (1.0 if i == j else 0.0)) > _RIGID_TOLERANCE:
                return False
    return (T[0] * (T[5] * T[10] - T[6] * T[9]) - T[1] * (T[4] * T[10] - T[6] * T[8])
            + T[2] * (T[4] * T[9] - T[5] * T[8])) > 0.0


cdef inline bint _is_frame(cnp.ndarray frame) noexcept:
    """A (4, 4) C-contiguous, aligned, native float64 array: what the C reads 16 doubles of
    (read from the array struct: no Python call on the path of every pose)."""
    return (frame is not None and cnp.PyArray_TYPE(frame) == cnp.NPY_DOUBLE
            and cnp.PyArray_ISNOTSWAPPED(frame)
            and cnp.PyArray_NDIM(frame) == 2 and cnp.PyArray_DIM(frame, 0) == 4
            and cnp.PyArray_DIM(frame, 1) == 4 and cnp.PyArray_ISCARRAY_RO(frame))


cdef int _check_rigid(cnp.ndarray poses, Py_ssize_t count) except -1:
    """ValueError naming the first pose of T that is not a rigid transform."""
    cdef const double *T = <const double *> cnp.PyArray_DATA(poses)
    cdef Py_ssize_t k
    for k in range(1 if count < 0 else count):
        if not _is_rigid(T + 16 * k):
            where = "" if count < 0 else f" (pose {k})"
            raise ValueError(f"T: expected a rigid transform (orthonormal rotation with "
                             f"determinant +1, last row 0 0 0 1){where}, got "
                             f"{np.asarray(poses).reshape(-1, 4, 4)[k].tolist()}")
    return 0


cdef inline bint _representative(double *q, double ref, double low, double high,
                                 bint periodic) noexcept nogil:
    """Move q to the value q + 2 pi k within [low, high] nearest ref; False if none."""
    if not periodic:
        if q[0] < low - _TOLERANCE or q[0] > high + _TOLERANCE:
            return False
        q[0] = min(max(q[0], low), high)
        return True
    # Common cases: q within the limits and within pi of ref is the nearest representative;
    # so is q within the limits when q - 2 pi and q + 2 pi are both outside them (a range
    # shorter than 2 pi, or q near its middle).
    if low <= q[0] <= high and (fabs(q[0] - ref) <= 3.141592653589793 or (
            q[0] - TWO_PI < low - _TOLERANCE and q[0] + TWO_PI > high + _TOLERANCE)):
        return True
    # The representative nearest ref; if it lies beyond a limit, the first one inside that
    # limit (all the others inside are farther from ref), if it is within the other limit.
    cdef double lowest = low - _TOLERANCE, highest = high + _TOLERANCE
    cdef double x = q[0] + TWO_PI * floor((ref - q[0]) * _INVERSE_TWO_PI + 0.5)
    if x < lowest:
        x += TWO_PI * ceil((lowest - x) * _INVERSE_TWO_PI)
    elif x > highest:
        x -= TWO_PI * ceil((x - highest) * _INVERSE_TWO_PI)
    if x < lowest or x > highest:
        return False
    q[0] = min(max(x, low), high)
    return True


cdef inline void _a5_bit(const double *q, Py_ssize_t n, double *status) noexcept nogil:
    """Bit 2 of the Status word (A5 <= 0) follows the representative of A5."""
    if n > 4 and (q[4] <= 0.0) != ((<cnp.int64_t> status[0]) & 4 != 0):
        status[0] += _A5_BIT if q[4] <= 0.0 else -_A5_BIT


cdef inline void _nearest_reference(double *q, double ref, bint periodic) noexcept nogil:
    """Move a revolute q to the value q + 2 pi k nearest ref, limits ignored."""
    if periodic:
        q[0] += TWO_PI * floor((ref - q[0]) * _INVERSE_TWO_PI + 0.5)


cdef extern from *:
    """
    /* The joint limits of one pose's branches four branches per vector: each joint value
     * moved as _representative and _nearest_reference move it, written with the operators of
     * GCC's vector extension, which round each lane as the scalar operation rounds it (no
     * fused multiply-add: the target is AVX2 without FMA, and the build is ISO C), floor and
     * ceil exact (vroundpd), comparisons ordered (false with a NaN) as the scalar ones, and
     * every choice a per-lane select: a lane equals the scalar code bit for bit. Where the
     * scalar code branches on each value (within the limits? near the reference?), both ways
     * are computed here and one chosen per lane. Only the lanes of branches the kernel solved
     * (valid != 0) take the new values; the others are written back as read. bad[b] = 1
     * where one of branch b's joints has no representative within its limits. Where the CPU
     * has no AVX2 (or KERNEL_MATH_PORTABLE=1, as for the kernels), the scalar code runs:
     * kr16_models_limits_four_available() is 0 and kr16_models_limits_four is not called. */
    #include <stdlib.h>
    #include <string.h>
    #if defined(__GNUC__) && defined(__x86_64__)
    typedef double kr16_models_v4 __attribute__((vector_size(32)));
    typedef long long kr16_models_m4 __attribute__((vector_size(32)));
    #define KR16_MODELS_AVX2 __attribute__((target("avx2")))

    KR16_MODELS_AVX2 static inline kr16_models_v4 kr16_models_select(
        kr16_models_m4 mask, kr16_models_v4 yes, kr16_models_v4 no)
    {
        return (kr16_models_v4) ((mask & (kr16_models_m4) yes) | (~mask & (kr16_models_m4) no));
    }

    KR16_MODELS_AVX2 static inline kr16_models_v4 kr16_models_splat(double x)
    {
        return (kr16_models_v4) {x, x, x, x};
    }

    KR16_MODELS_AVX2 static void kr16_models_limits_four(
        Py_ssize_t branches, Py_ssize_t n, double *solutions, const double *valid,
        const double *ref, const double *q_min, const double *q_max,
        const unsigned char *periodic, double two_pi, double inverse_two_pi, double pi,
        double tolerance, unsigned char *bad)
    {
        const kr16_models_m4 magnitude = {~(1LL << 63), ~(1LL << 63), ~(1LL << 63),
                                          ~(1LL << 63)};
        const kr16_models_v4 turn = kr16_models_splat(two_pi);
        const kr16_models_v4 inverse = kr16_models_splat(inverse_two_pi);
        const kr16_models_v4 half = kr16_models_splat(0.5), half_turn = kr16_models_splat(pi);
        Py_ssize_t g, i, j;
        for (g = 0; g < branches; g += 4) {
            const Py_ssize_t lanes = branches - g < 4 ? branches - g : 4;
            kr16_models_m4 used, failed = {0, 0, 0, 0};
            for (i = 0; i < 4; ++i)
                used[i] = (i < lanes && valid[g + i] != 0.0) ? -1 : 0;
            for (i = 0; i < lanes; ++i)
                bad[g + i] = 0;
            if (!(used[0] | used[1] | used[2] | used[3]))
                continue;  /* no branch of the four was solved: nothing to move */
            for (j = 0; j < n; ++j) {
                kr16_models_v4 x = {0.0, 0.0, 0.0, 0.0}, value;
                kr16_models_m4 ok;
                const kr16_models_v4 r = kr16_models_splat(ref[j]);
                const kr16_models_v4 low = kr16_models_splat(q_min[j]);
                const kr16_models_v4 high = kr16_models_splat(q_max[j]);
                const kr16_models_v4 lowest = low - kr16_models_splat(tolerance);
                const kr16_models_v4 highest = high + kr16_models_splat(tolerance);
                if (lanes == 4) {
                    x = (kr16_models_v4) {solutions[g * n + j], solutions[(g + 1) * n + j],
                                          solutions[(g + 2) * n + j],
                                          solutions[(g + 3) * n + j]};
                } else {
                    for (i = 0; i < lanes; ++i)
                        x[i] = solutions[(g + i) * n + j];
                }
                if (!periodic[j]) {
                    /* Within the limits (with the tolerance): put on them; else left. */
                    kr16_models_v4 clamped = kr16_models_select(low > x, low, x);
                    clamped = kr16_models_select(high < clamped, high, clamped);
                    ok = ~((x < lowest) | (x > highest));
                    value = kr16_models_select(ok, clamped, x);
                } else {
                    /* x itself where it is within the limits and either within pi of the
                     * reference or the only representative within them; else the one
                     * nearest the reference, stepped inside the limit it lies beyond. */
                    const kr16_models_m4 keep = (low <= x) & (x <= high) & (
                        ((kr16_models_v4) ((kr16_models_m4) (x - r) & magnitude) <= half_turn)
                        | ((x - turn < lowest) & (x + turn > highest)));
                    const kr16_models_v4 nearest = x + turn * __builtin_ia32_roundpd256(
                        (r - x) * inverse + half, 0x9);
                    const kr16_models_v4 up = nearest + turn * __builtin_ia32_roundpd256(
                        (lowest - nearest) * inverse, 0xA);
                    const kr16_models_v4 down = nearest - turn * __builtin_ia32_roundpd256(
                        (nearest - highest) * inverse, 0xA);
                    const kr16_models_v4 stepped = kr16_models_select(
                        nearest < lowest, up, kr16_models_select(nearest > highest, down,
                                                                 nearest));
                    const kr16_models_m4 inside = ~((stepped < lowest) | (stepped > highest));
                    kr16_models_v4 clamped = kr16_models_select(low > stepped, low, stepped);
                    clamped = kr16_models_select(high < clamped, high, clamped);
                    value = kr16_models_select(keep, x, kr16_models_select(inside, clamped,
                                                                           nearest));
                    ok = keep | inside;
                }
                /* A branch the kernel did not solve keeps its values (the same bits). */
                value = kr16_models_select(used, value, x);
                failed |= used & ~ok;
                if (lanes == 4) {
                    solutions[g * n + j] = value[0];
                    solutions[(g + 1) * n + j] = value[1];
                    solutions[(g + 2) * n + j] = value[2];
                    solutions[(g + 3) * n + j] = value[3];
                } else {
                    for (i = 0; i < lanes; ++i)
                        solutions[(g + i) * n + j] = value[i];
                }
            }
            for (i = 0; i < lanes; ++i)
                bad[g + i] = failed[i] != 0;
        }
    }

    static int kr16_models_limits_four_available(void)
    {
        const char *portable = getenv("KERNEL_MATH_PORTABLE");
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx2") && !(portable && strcmp(portable, "1") == 0);
    }
    #else
    static void kr16_models_limits_four(
        Py_ssize_t branches, Py_ssize_t n, double *solutions, const double *valid,
        const double *ref, const double *q_min, const double *q_max,
        const unsigned char *periodic, double two_pi, double inverse_two_pi, double pi,
        double tolerance, unsigned char *bad)
    {
        abort();  /* never called: kr16_models_limits_four_available() is 0 */
    }

    static int kr16_models_limits_four_available(void)
    {
        return 0;
    }
    #endif
    """
    void _limits_four "kr16_models_limits_four"(
        Py_ssize_t branches, Py_ssize_t n, double *solutions, const double *valid,
        const double *ref, const double *q_min, const double *q_max,
        const unsigned char *periodic, double two_pi, double inverse_two_pi, double pi,
        double tolerance, unsigned char *bad) noexcept nogil
    bint _limits_four_available "kr16_models_limits_four_available"() noexcept nogil


#: Whether the joint limits of ikine_all run four branches per vector (see _limits): where
#: the CPU has AVX2 and KERNEL_MATH_PORTABLE=1 is not set.
cdef bint _FOUR_LANES_AVAILABLE = _limits_four_available()
cdef bint _FOUR_LANES = _FOUR_LANES_AVAILABLE


def _four_lanes(enabled=None):
    """Whether the solvers' joint limits run four branches per vector; ``enabled`` (a bool)
    sets it first, for the tests and the benchmark, which compare the two paths (True only
    where the path is available: ValueError otherwise)."""
    global _FOUR_LANES
    if enabled is not None:
        if enabled and not _FOUR_LANES_AVAILABLE:
            raise ValueError("enabled: the four-lane path needs a CPU with AVX2 (and "
                             "KERNEL_MATH_PORTABLE not set to 1)")
        _FOUR_LANES = bool(enabled)
    return bool(_FOUR_LANES)


cdef void _limits(Py_ssize_t branches, Py_ssize_t n, double *solutions, double *valid,
                  double *status, const double *ref, const double *q_min, const double *q_max,
                  const unsigned char *periodic, bint a5_bit,
                  unsigned char *reachable, bint four_lanes) noexcept nogil:
    """Every branch of one pose after the joint limits, in place: its joints moved to their
    representatives, valid = 0 if one has none (that joint then the value nearest ref, beyond
    its limits, so the branch keeps the angles that solve the pose); reachable: the pose had
    a real branch. A branch without a solution (valid = 0 from the kernel) is left as it is
    (NaN). a5_bit: the status has KUKA's A5 bit, updated to the representative of A5.
    ``four_lanes``: four branches per vector (where the CPU has AVX2; the same values bit for
    bit), else one value at a time."""
    cdef Py_ssize_t b, j
    cdef double *q
    cdef unsigned char bad[MAX_BRANCHES]
    four_lanes = four_lanes and branches <= MAX_BRANCHES
    if four_lanes:
        _limits_four(branches, n, solutions, valid, ref, q_min, q_max, periodic, TWO_PI,
                     _INVERSE_TWO_PI, 3.141592653589793, _TOLERANCE, bad)
    reachable[0] = 0
    for b in range(branches):
        if valid[b] == 0.0:
            continue
        reachable[0] = 1
        q = solutions + b * n
        if four_lanes:
            if bad[b]:
                valid[b] = 0.0
        else:
            for j in range(n):
                if not _representative(q + j, ref[j], q_min[j], q_max[j], periodic[j]):
                    _nearest_reference(q + j, ref[j], periodic[j])
                    valid[b] = 0.0
        if a5_bit:
            _a5_bit(q, n, status + b)


def _limits_paths(solutions, valid, status, ref, q_min, q_max, periodic, bint a5_bit):
    """The joint limits of one pose's branches (:func:`_limits`) both ways, for the tests:
    ``(scalar, four)``, each ``(solutions, valid, status, reachable)`` computed on copies of
    the inputs, (branches, n), (branches,), (branches,), with ref, q_min, q_max, periodic (n,);
    ``four`` is None where the four-lane path is not available (no AVX2, or
    KERNEL_MATH_PORTABLE=1)."""
    solutions = np.array(solutions, dtype=np.float64, order="C", ndmin=2)
    cdef Py_ssize_t branches = solutions.shape[0], n = solutions.shape[1]
    if branches > MAX_BRANCHES or n > MAX_JOINTS:
        raise ValueError(f"solutions: at most {MAX_BRANCHES} branches of {MAX_JOINTS} joints, "
                         f"got shape {solutions.shape}")
    arrays = [np.array(a, dtype=np.float64, order="C") for a in (valid, status)]
    joints = [np.array(a, dtype=np.float64, order="C") for a in (ref, q_min, q_max)]
    cdef cnp.ndarray flags = np.array(periodic, dtype=np.uint8, order="C")
    for name, array, size in (("valid", arrays[0], branches), ("status", arrays[1], branches),
                              ("ref", joints[0], n), ("q_min", joints[1], n),
                              ("q_max", joints[2], n), ("periodic", flags, n)):
        if array.shape != (size,):
            raise ValueError(f"{name}: expected shape ({size},), got {array.shape}")
    results = []
    cdef unsigned char reachable
    cdef cnp.ndarray s, v, st
    for four in (False, True):
        if four and not _FOUR_LANES_AVAILABLE:
            results.append(None)
            continue
        s, v, st = solutions.copy(), arrays[0].copy(), arrays[1].copy()
        _limits(branches, n, _data(s), _data(v), _data(st), _data(joints[0]), _data(joints[1]),
                _data(joints[2]), <const unsigned char *> cnp.PyArray_DATA(flags), a5_bit,
                &reachable, four)
        results.append((s, v, st, reachable))
    return tuple(results)


cdef Py_ssize_t _nearest_within_limits(Py_ssize_t branches, Py_ssize_t n, double *solutions,
                                       const double *valid, double *status, const double *ref,
                                       const double *q_min, const double *q_max,
                                       const unsigned char *periodic, const double *weights,
                                       bint a5_bit, unsigned char *reachable) noexcept nogil:
    """The valid branch within the limits nearest ref by sum_j weights[j] (q_j - ref_j)^2, its
    joints moved to their representatives (-1 if none). A branch is dropped as soon as its
    partial distance reaches the best one, so the losers' remaining joints are never moved;
    on a tie the first branch wins."""
    cdef Py_ssize_t b, j, best = -1
    cdef double distance, best_distance = INFINITY, d
    cdef double *q
    cdef bint candidate
    reachable[0] = 0
    for b in range(branches):
        if valid[b] == 0.0:
            continue
        reachable[0] = 1
        q = solutions + b * n
        distance, candidate = 0.0, True
        for j in range(n):
            if not _representative(q + j, ref[j], q_min[j], q_max[j], periodic[j]):
                candidate = False
                break
            d = q[j] - ref[j]
            distance += weights[j] * d * d
            if distance >= best_distance:
                candidate = False
                break
        if candidate:
            best, best_distance = b, distance
    if best >= 0 and a5_bit:
        _a5_bit(solutions + best * n, n, status + best)
    return best


cdef extern from *:
    """
    /* A tuple of subtype `type` holding `items`: what tuple.__new__(type, items) makes, by
     * tuple's own constructor, without the lookup and call of the Python-level method. */
    static PyObject *kr16_models_tuple_of_type(PyObject *type, PyObject *items)
    {
        PyObject *arguments = PyTuple_Pack(1, items);
        PyObject *result;
        if (arguments == NULL)
            return NULL;
        result = PyTuple_Type.tp_new((PyTypeObject *) type, arguments, NULL);
        Py_DECREF(arguments);
        return result;
    }
    """
    object tuple_of_type "kr16_models_tuple_of_type"(object type, object items)


cdef inline bint _matches(const double *pose, const double *T) noexcept nogil:
    """fkine(q) = T within IK_TOLERANCE: the rotation and position entries of the two 4x4
    row-major poses."""
    cdef Py_ssize_t i
    for i in range(12):
        if not fabs(pose[i] - T[i]) <= _IK_TOLERANCE:
            return False
    return True


cdef inline double *_data(cnp.ndarray array):
    return <double *> cnp.PyArray_DATA(array)


# The kernel and the selection in one call ---------------------------------------------------
ctypedef void (*ikine_kernel)(const double *T, const double *q_ref, const double *base,
                              const double *tool, double *solutions, double *valid,
                              double *status) noexcept nogil
# ikine_nominal: the description's base and tool compiled in.
ctypedef void (*ikine_nominal_kernel)(const double *T, const double *q_ref, double *solutions,
                                      double *valid, double *status) noexcept nogil

# fkine and fkine_nominal: what every returned solution is checked with.
ctypedef void (*fkine_kernel)(const double *q, const double *base, const double *tool,
                              double *T) noexcept nogil
ctypedef void (*fkine_nominal_kernel)(const double *q, double *T) noexcept nogil
# Their batch functions: count states, one after the other (the FK check of ikine_all).
ctypedef void (*fkine_batch_kernel)(size_t count, const double *q, const double *base,
                                    const double *tool, double *T) noexcept nogil
ctypedef void (*fkine_nominal_batch_kernel)(size_t count, const double *q,
                                            double *T) noexcept nogil

# The batch kernels of ikine and ikine_nominal: count poses, one after the other.
ctypedef void (*ikine_batch_kernel)(size_t count, const double *T, const double *q_ref,
                                    const double *base, const double *tool, double *solutions,
                                    double *valid, double *status) noexcept nogil
ctypedef void (*ikine_nominal_batch_kernel)(size_t count, const double *T, const double *q_ref,
                                            double *solutions, double *valid,
                                            double *status) noexcept nogil

# Room for one pose's kernel outputs (the KR16: 8 branches of 6 joints), and the poses a batch
# gives the batch kernel per call (four per vector where it has the vector path).
cdef enum:
    MAX_BRANCHES = 8
    MAX_JOINTS = 16
    CHUNK = 16


cdef class Solver:
    """A robot's closed-form kernel (from its module's ``CAPSULES["ikine"]``, or
    ``CAPSULES["ikine_nominal"]`` with ``frames=False``: the description's base and tool
    compiled in), its forward kinematics (``CAPSULES["fkine"]`` or ``"fkine_nominal"``, the
    same frames) and its joint limits: :meth:`nearest` and :meth:`all` check the poses (rigid
    transforms) and the reference, run the kernel pose by pose into scratch memory, apply the
    selection and check that the FK of every solution they return reproduces its pose within
    IK_TOLERANCE, so that only the results are allocated. ``a5_bit``: the kernel's status
    holds KUKA's A5 <= 0 bit (4), to be recomputed for A5's representative (spherical-wrist
    arms).

    The reference of a limited revolute joint must lie within a turn of its range; that of an
    endless one is reduced exactly to [-pi, pi] for the kernel and the selection, and its turns
    added back to the solutions (beyond ENDLESS_REFERENCE_BOUND it counts modulo 2 pi only)."""

    cdef ikine_kernel kernel
    cdef ikine_nominal_kernel nominal
    cdef ikine_batch_kernel batch_kernel
    cdef ikine_nominal_batch_kernel batch_nominal
    cdef bint has_batch
    cdef fkine_kernel forward
    cdef fkine_nominal_kernel forward_nominal
    cdef fkine_batch_kernel forward_batch
    cdef fkine_nominal_batch_kernel forward_nominal_batch
    cdef bint frames, any_endless, verify, a5_bit, has_forward_batch
    cdef Py_ssize_t n, branches
    cdef cnp.ndarray q_min, q_max, periodic, weights, middle, endless
    # Their data, read by the loops without the GIL (the arrays are the solver's own, never
    # replaced): q_min, q_max, weights, periodic.
    cdef const double *low
    cdef const double *high
    cdef const double *weight
    cdef const unsigned char *revolute
    cdef object result
    cdef cnp.int64_t solved, unreachable, outside_limits, inaccurate

    def __init__(self, capsule, Py_ssize_t branches, q_min, q_max, periodic, weights, middle,
                 bint frames=True, fkine=None, bint a5_bit=False, result=None, batch=None,
                 fkine_batch=None):
        """q_min, q_max, weights, middle: (n,) float64; periodic (n,) uint8; frames: whether
        the kernel takes the base and tool poses; fkine: the capsule of ``fkine`` (or
        ``fkine_nominal`` with ``frames=False``) every returned solution is checked with
        (:mod:`kr16_models.ikine` always passes it; without it, the kernel's answer is
        returned unchecked); a5_bit: see the class; result: what :meth:`solution` returns,
        ``(cls, solved, unreachable, outside_limits, inaccurate)``: a tuple subclass of the
        four fields (q, success, status, configuration), such as
        :class:`kr16_models.ikine.IKSolution`, and the status codes it reports; batch: the
        capsule of the same kernel's batch function (``BATCH_CAPSULES["ikine"]`` or
        ``"ikine_nominal"``), which then solves the poses of a batch CHUNK at a time (four per
        vector where the module has the vector path; the same results as pose by pose);
        fkine_batch: the batch function of the fkine kernel (``BATCH_CAPSULES["fkine"]`` or
        ``"fkine_nominal"``, with fkine), which then checks the branches of :meth:`all` a
        pose, or CHUNK poses, per call, and the first candidates of CHUNK poses of
        :meth:`nearest` (with batch) per call (the same values as state by state)."""
        self.frames = frames
        self.a5_bit = a5_bit
        if result is not None:
            cls, self.solved, self.unreachable, self.outside_limits, self.inaccurate = result
            if not (isinstance(cls, type) and issubclass(cls, tuple)):  # tuple_of_type
                raise TypeError(f"result: expected a tuple subclass first, got {cls!r}")
            self.result = cls
        self.n = np.shape(q_min)[0] if np.ndim(q_min) == 1 else -1
        if self.n < 1 or branches < 1 or branches > MAX_BRANCHES or self.n > MAX_JOINTS:
            raise ValueError(f"ikine: {branches} branches of {self.n} joints: expected 1 to "
                             f"{MAX_BRANCHES} branches of 1 to {MAX_JOINTS} joints")
        self.branches = branches
        self.q_min, self.q_max, self.weights, self.middle = (
            np.ascontiguousarray(a, dtype=np.float64) for a in (q_min, q_max, weights, middle))
        self.periodic = np.ascontiguousarray(periodic, dtype=np.uint8)
        cdef object limit
        for name, limit in (("q_min", self.q_min), ("q_max", self.q_max),
                            ("periodic", self.periodic), ("weights", self.weights),
                            ("middle", self.middle)):
            if np.shape(limit) != (self.n,):
                raise ValueError(f"{name}: expected shape ({self.n},), got {np.shape(limit)}")
        self.low, self.high, self.weight = _data(self.q_min), _data(self.q_max), _data(self.weights)
        self.revolute = <const unsigned char *> cnp.PyArray_DATA(self.periodic)
        # The kernel writes branches x n solutions and reads 16-double poses: only a capsule of
        # exactly that signature is called.
        outputs = [("solutions", branches * self.n), ("valid", branches), ("status", branches)]
        frames_in = [("base", 16), ("tool", 16)] if frames else []
        cdef void *pointer = kernel_pointer(
            capsule, "ikine" if frames else "ikine_nominal",
            [("T", 16), ("q_ref", self.n)] + frames_in, outputs)
        self.kernel = <ikine_kernel> pointer
        self.nominal = <ikine_nominal_kernel> pointer
        self.has_batch = batch is not None
        if self.has_batch:
            pointer = batch_kernel_pointer(
                batch, "ikine" if frames else "ikine_nominal",
                [("T", 16, True), ("q_ref", self.n, True)]
                + [(name, size, False) for name, size in frames_in], outputs)
            self.batch_kernel = <ikine_batch_kernel> pointer
            self.batch_nominal = <ikine_nominal_batch_kernel> pointer
        cdef void *forward = NULL
        self.verify = fkine is not None
        if self.verify:
            forward = kernel_pointer(fkine, "fkine" if frames else "fkine_nominal",
                                     [("q", self.n)] + frames_in, [("T", 16)])
        self.forward = <fkine_kernel> forward
        self.forward_nominal = <fkine_nominal_kernel> forward
        self.has_forward_batch = fkine_batch is not None
        if self.has_forward_batch:
            if not self.verify:
                raise ValueError("fkine_batch: given without fkine")
            forward = batch_kernel_pointer(
                fkine_batch, "fkine" if frames else "fkine_nominal",
                [("q", self.n, True)] + [(name, size, False) for name, size in frames_in],
                [("T", 16)])
            self.forward_batch = <fkine_batch_kernel> forward
            self.forward_nominal_batch = <fkine_nominal_batch_kernel> forward
        self.endless = np.ascontiguousarray(
            (self.periodic != 0) & ~np.isfinite(self.q_min) & ~np.isfinite(self.q_max),
            dtype=np.uint8)
        self.any_endless = bool(self.endless.any())

    cdef cnp.ndarray _reference(self, object q_ref, Py_ssize_t count, Py_ssize_t *stride):
        """q_ref checked: one configuration (for every pose) or one per pose (stride n); a
        limited revolute joint's value within a turn of its range."""
        cdef Py_ssize_t other, k, j, n = self.n
        cdef cnp.ndarray ref = as_states(self.middle if q_ref is None else q_ref, self.n,
                                         "q_ref", &other)
        if other >= 0:
            same_count(other, count, "q_ref", "T")
        stride[0] = 0 if other < 0 else self.n
        if q_ref is None:
            return ref
        cdef const double *r = _data(ref)
        cdef const double *low = self.low
        cdef const double *high = self.high
        for k in range(1 if other < 0 else other):
            for j in range(n):
                if self.revolute[j] and (r[n * k + j] < low[j] - TWO_PI
                                         or r[n * k + j] > high[j] + TWO_PI):
                    where = "" if other < 0 else f"state {k}, "
                    raise ValueError(
                        f"q_ref: {where}joint {j + 1} is {r[n * k + j]!r} rad, more than a turn "
                        f"outside its range [{low[j]!r}, {high[j]!r}]")
        return ref

    cdef int _check_frames(self, cnp.ndarray base, cnp.ndarray tool) except -1:
        """The C reads 16 doubles of each: float64, C-contiguous, (4, 4) (the Robot keeps them
        so; anything else is refused rather than read out of bounds)."""
        if not (_is_frame(base) and _is_frame(tool)):
            for name, frame in (("base", base), ("tool", tool)):
                if not _is_frame(frame):
                    raise ValueError(f"{name}: expected a C-contiguous float64 (4, 4) array, "
                                     f"got {getattr(frame, 'dtype', type(frame).__name__)} "
                                     f"{np.shape(frame)}")
        return 0

    cdef inline void _solve(self, const double *T, const double *ref, const double *base,
                            const double *tool, double *solutions, double *valid,
                            double *status) noexcept nogil:
        if self.frames:
            self.kernel(T, ref, base, tool, solutions, valid, status)
        else:
            self.nominal(T, ref, solutions, valid, status)

    cdef inline const double *_reduce(self, const double *ref, double *reduced,
                                      double *turns) noexcept nogil:
        """The reference the kernel and the selection see: endless joints reduced to
        [-pi, pi], the 2 pi k taken off in turns (zero for every other joint)."""
        cdef Py_ssize_t j
        if not self.any_endless:
            return ref
        cdef const unsigned char *e = <const unsigned char *> cnp.PyArray_DATA(self.endless)
        for j in range(self.n):
            if e[j]:
                reduced[j] = _reduced(ref[j], turns + j)
            else:
                reduced[j], turns[j] = ref[j], 0.0
        return reduced

    cdef inline bint _verified(self, const double *q, const double *T, const double *base,
                               const double *tool) noexcept nogil:
        """Whether fkine(q) = T within IK_TOLERANCE (rotation and position entries); True for
        a solver made without fkine."""
        cdef double pose[16]
        if not self.verify:
            return True
        if self.frames:
            self.forward(q, base, tool, pose)
        else:
            self.forward_nominal(q, pose)
        return _matches(pose, T)

    cdef inline void _add_turns(self, double *q, const double *turns) noexcept nogil:
        """The reference's turns added to a solution q (endless joints; nothing otherwise)."""
        cdef Py_ssize_t i
        if self.any_endless:
            for i in range(self.n):
                q[i] += turns[i]

    def nearest(self, T, q_ref, cnp.ndarray base, cnp.ndarray tool, bint follow=False):
        """The valid branch nearest q_ref (None: the middle of the ranges) for one pose
        (4, 4) or a batch (N, 4, 4): ``(q, branch, configuration, reachable)`` as
        they are documented in :func:`kr16_models.ikine.ikine` (the branch index too, -1 if
        none; ``reachable``: 1 if the pose had a real branch before the limits, 2 if a branch
        within the limits failed the FK check), as Python scalars for one pose and (N,) int64
        / uint8 arrays for a batch. ``base`` and ``tool``: the robot's poses, C-contiguous
        float64 (4, 4), as the Robot keeps them (checked). ``follow``: a path, each
        pose solved nearest the last solved pose's solution, the first nearest q_ref (then one
        configuration); base and tool are checked."""
        return self._nearest(T, q_ref, base, tool, follow, False)

    def solution(self, T, q_ref, cnp.ndarray base, cnp.ndarray tool, bint follow=False):
        """:meth:`nearest` as the ``result`` given to the constructor: ``cls(q, success,
        status, configuration)``, success ``branch >= 0``, status the code of ``solved``,
        ``inaccurate`` (a branch failed the FK check and none passed), ``outside_limits``
        (a real branch, none within the limits) or ``unreachable``, configuration -1 where
        not solved; Python scalars for one pose, (N,) arrays (bool, int64, int64) for a
        batch. Built here, so that one pose costs a single call from Python."""
        if self.result is None:
            raise ValueError("solution: this Solver was made without result=")
        return self._nearest(T, q_ref, base, tool, follow, True)

    cdef object _nearest(self, T, q_ref, cnp.ndarray base, cnp.ndarray tool, bint follow,
                         bint as_result):
        self._check_frames(base, tool)
        cdef Py_ssize_t count, stride, k, n = self.n
        cdef cnp.ndarray poses = as_matrices(T, 4, 4, "T", "transform", &count)
        _check_rigid(poses, count)
        cdef cnp.ndarray ref = self._reference(q_ref, count, &stride)
        if follow and stride != 0:
            raise ValueError(f"q_ref: a path starts from one configuration of {n} joint "
                             f"values, got shape {np.shape(q_ref)}")
        cdef bint single = count < 0
        cdef Py_ssize_t poses_count = 1 if single else count
        cdef cnp.npy_intp shape[2]
        shape[0], shape[1] = poses_count, n
        cdef cnp.ndarray q = (cnp.PyArray_EMPTY(1, shape + 1, cnp.NPY_DOUBLE, 0) if single
                              else cnp.PyArray_EMPTY(2, shape, cnp.NPY_DOUBLE, 0))
        cdef cnp.int64_t one_branch, one_code
        cdef unsigned char one_reachable
        cdef cnp.ndarray branch, codes, reachable
        cdef cnp.int64_t *b = &one_branch
        cdef cnp.int64_t *c = &one_code
        cdef unsigned char *out = &one_reachable
        if not single:
            branch = cnp.PyArray_EMPTY(1, shape, cnp.NPY_INT64, 0)
            codes = cnp.PyArray_EMPTY(1, shape, cnp.NPY_INT64, 0)
            reachable = cnp.PyArray_EMPTY(1, shape, cnp.NPY_UINT8, 0)
            b = <cnp.int64_t *> cnp.PyArray_DATA(branch)
            c = <cnp.int64_t *> cnp.PyArray_DATA(codes)
            out = <unsigned char *> cnp.PyArray_DATA(reachable)
        cdef const double *T_data = _data(poses)
        cdef const double *r = _data(ref)
        cdef const double *B = _data(base)
        cdef const double *E = _data(tool)
        cdef double *best = _data(q)
        if single:  # one pose: a few hundred ns, not worth releasing the GIL for
            self._nearest_poses(1, T_data, r, stride, B, E, follow, best, b, c, out)
        else:
            with nogil:
                self._nearest_poses(poses_count, T_data, r, stride, B, E, follow, best, b, c,
                                    out)
        if not as_result:
            if single:
                return q, one_branch, one_code, one_reachable
            return q, branch, codes, reachable
        if single:
            return tuple_of_type(self.result, (q, one_branch >= 0,
                                               self._status(one_branch, one_reachable),
                                               one_code))
        cdef cnp.ndarray success = cnp.PyArray_EMPTY(1, shape, cnp.NPY_BOOL, 0)
        cdef cnp.ndarray status = cnp.PyArray_EMPTY(1, shape, cnp.NPY_INT64, 0)
        cdef unsigned char *ok = <unsigned char *> cnp.PyArray_DATA(success)
        cdef cnp.int64_t *code = <cnp.int64_t *> cnp.PyArray_DATA(status)
        for k in range(poses_count):
            ok[k] = b[k] >= 0
            code[k] = self._status(b[k], out[k])
        return tuple_of_type(self.result, (q, success, status, codes))

    cdef inline cnp.int64_t _status(self, cnp.int64_t branch, unsigned char reachable) noexcept:
        """The status code of one pose's result (see :meth:`solution`)."""
        if branch >= 0:
            return self.solved
        if reachable == 2:
            return self.inaccurate
        return self.outside_limits if reachable else self.unreachable

    cdef void _nearest_poses(self, Py_ssize_t poses_count, const double *T_data,
                             const double *r, Py_ssize_t stride, const double *B,
                             const double *E, bint follow, double *best,
                             cnp.int64_t *b, cnp.int64_t *c, unsigned char *out) noexcept nogil:
        """The loop of :meth:`nearest` over ``poses_count`` poses (see there), writing each
        pose's q into ``best`` and its branch, configuration and reachable into b, c, out."""
        cdef Py_ssize_t k, i, size, n = self.n, m = self.branches
        cdef double solutions[CHUNK * MAX_BRANCHES * MAX_JOINTS]
        cdef double valid[CHUNK * MAX_BRANCHES]
        cdef double status[CHUNK * MAX_BRANCHES]
        cdef double references[CHUNK * MAX_JOINTS]
        cdef double turns[CHUNK * MAX_JOINTS]
        cdef bint passed[CHUNK]
        cdef const double *reference
        # A path (follow) needs each pose's reference from the last solution: pose by pose.
        cdef bint batch = self.has_batch and not follow and poses_count >= 4
        # The first candidates of a chunk checked together (see _check_nearest).
        cdef bint together = batch and self.has_forward_batch
        k = 0
        while k < poses_count:
            if batch:
                size = min(<Py_ssize_t> CHUNK, poses_count - k)
                self._references(size, r + stride * k, stride, references, turns)
                self._solve_batch(size, T_data + 16 * k, references, B, E, solutions, valid,
                                  status)
                reference = references
            else:
                size = 1
                reference = self._reduce(r + stride * k, references, turns)
                self._solve(T_data + 16 * k, reference, B, E, solutions, valid, status)
            if together:
                # Each pose's nearest branch within the limits, checked by one call of the
                # batch fkine kernel; the selection goes on from there (another branch only
                # where the check failed).
                for i in range(size):
                    b[k + i] = self._nearest_branch(solutions + m * n * i, valid + m * i,
                                                    status + m * i, reference + n * i,
                                                    turns + n * i, out + k + i)
                self._check_nearest(size, solutions, b + k, T_data + 16 * k, B, E, passed)
            for i in range(size):
                self._select(solutions + m * n * i, valid + m * i, status + m * i,
                             reference + n * i, turns + n * i, T_data + 16 * (k + i), B, E,
                             best + n * (k + i), b + k + i, c + k + i, out + k + i,
                             together, together and passed[i])
            if follow and b[k] >= 0:
                r = best + n * k  # the next pose's reference (stride 0)
            k += size

    cdef inline cnp.int64_t _nearest_branch(self, double *solutions, const double *valid,
                                            double *status, const double *reference,
                                            const double *turns,
                                            unsigned char *out) noexcept nogil:
        """The valid branch nearest ``reference`` within the limits (-1 if none), its joints
        moved to their representatives and the reference's turns added; reachable into
        ``out``."""
        cdef cnp.int64_t branch = _nearest_within_limits(
            self.branches, self.n, solutions, valid, status, reference, self.low, self.high,
            self.revolute, self.weight, self.a5_bit, out)
        if branch >= 0:
            self._add_turns(solutions + self.n * branch, turns)
        return branch

    cdef void _check_nearest(self, Py_ssize_t size, const double *solutions,
                             const cnp.int64_t *b, const double *T, const double *B,
                             const double *E, bint *passed) noexcept nogil:
        """The FK check of ``size`` poses' candidates (branch b[i] of pose i, -1: none) by one
        call of the batch fkine kernel: passed[i] whether it reproduces T[i]."""
        cdef Py_ssize_t i, j, count = 0, n = self.n, m = self.branches
        cdef double q[CHUNK * MAX_JOINTS]
        cdef double poses[CHUNK * 16]
        cdef Py_ssize_t owner[CHUNK]
        for i in range(size):
            passed[i] = b[i] < 0
            if b[i] >= 0:
                for j in range(n):
                    q[n * count + j] = solutions[m * n * i + n * b[i] + j]
                owner[count] = i
                count += 1
        self._forward(count, q, B, E, poses)
        for i in range(count):
            passed[owner[i]] = _matches(poses + 16 * i, T + 16 * owner[i])

    cdef inline void _forward(self, Py_ssize_t count, const double *q, const double *B,
                              const double *E, double *poses) noexcept nogil:
        """fkine of ``count`` states q (n each) into ``poses`` (16 each): one call of the batch
        fkine kernel where the solver has it, else one call per state (the same values)."""
        cdef Py_ssize_t i
        if count == 0:
            return
        if self.has_forward_batch:
            if self.frames:
                self.forward_batch(count, q, B, E, poses)
            else:
                self.forward_nominal_batch(count, q, poses)
            return
        for i in range(count):
            if self.frames:
                self.forward(q + self.n * i, B, E, poses + 16 * i)
            else:
                self.forward_nominal(q + self.n * i, poses + 16 * i)

    cdef inline void _select(self, double *solutions, double *valid, double *status,
                             const double *reference, const double *turns, const double *T,
                             const double *B, const double *E, double *best, cnp.int64_t *b,
                             cnp.int64_t *c, unsigned char *out, bint checked,
                             bint passed) noexcept nogil:
        """One pose of :meth:`nearest` after the kernel: the branch nearest ``reference``
        within the limits whose FK reproduces T into ``b`` (-1 if none), its configuration into
        ``c``, reachable into ``out``, its joint values (or NaN) into ``best``. ``checked``:
        the first candidate is b[0] already (:meth:`_nearest_branch`), and ``passed`` says
        whether it passed the FK check (:meth:`_check_nearest`)."""
        cdef Py_ssize_t j, n = self.n
        cdef bint inaccurate = False
        while True:
            if not checked:
                b[0] = self._nearest_branch(solutions, valid, status, reference, turns, out)
                passed = b[0] < 0 or self._verified(solutions + n * b[0], T, B, E)
            checked = False
            if passed:
                break
            valid[b[0]] = 0.0  # a rounding failure of the closed form: never returned
            inaccurate = True
        if b[0] < 0 and inaccurate:
            out[0] = 2
        elif inaccurate:
            out[0] = 1
        c[0] = -1 if b[0] < 0 else <cnp.int64_t> status[b[0]]
        for j in range(n):
            best[j] = NAN if b[0] < 0 else solutions[n * b[0] + j]

    cdef inline void _references(self, Py_ssize_t size, const double *r, Py_ssize_t stride,
                                 double *references, double *turns) noexcept nogil:
        """The references of ``size`` poses, one after the other, as the kernel and the
        selection see them (:meth:`_reduce`), and their turns."""
        cdef Py_ssize_t i, j, n = self.n
        cdef const double *reference
        for i in range(size):
            reference = self._reduce(r + stride * i, references + n * i, turns + n * i)
            if reference != references + n * i:
                for j in range(n):
                    references[n * i + j] = reference[j]

    cdef inline void _solve_batch(self, Py_ssize_t size, const double *T, const double *ref,
                                  const double *base, const double *tool, double *solutions,
                                  double *valid, double *status) noexcept nogil:
        if self.frames:
            self.batch_kernel(size, T, ref, base, tool, solutions, valid, status)
        else:
            self.batch_nominal(size, T, ref, solutions, valid, status)

    def all(self, T, q_ref, cnp.ndarray base, cnp.ndarray tool):
        """Every branch after the joint limits for one pose (4, 4) or a batch (N, 4, 4):
        ``(solutions, valid, configuration)``, (8, n), (8,) bool, (8,) int64 with a leading N
        for a batch, as documented in :class:`kr16_models.ikine.AllSolutions` (NaN rows and
        configuration -1 where a branch has no solution); a branch is valid only if its FK
        reproduces the pose within IK_TOLERANCE. Arguments as for :meth:`nearest`."""
        return self._all(T, q_ref, base, tool)

    cdef tuple _all(self, T, q_ref, cnp.ndarray base, cnp.ndarray tool):
        self._check_frames(base, tool)
        cdef Py_ssize_t count, stride, n = self.n, m = self.branches
        cdef cnp.ndarray poses = as_matrices(T, 4, 4, "T", "transform", &count)
        _check_rigid(poses, count)
        cdef cnp.ndarray ref = self._reference(q_ref, count, &stride)
        cdef bint single = count < 0
        cdef Py_ssize_t poses_count = 1 if single else count
        cdef cnp.npy_intp shape[3]
        shape[0], shape[1], shape[2] = poses_count, m, n
        cdef int first = 1 if single else 0
        cdef cnp.ndarray solutions = cnp.PyArray_EMPTY(3 - first, shape + first, cnp.NPY_DOUBLE, 0)
        cdef cnp.ndarray flags = cnp.PyArray_EMPTY(2 - first, shape + first, cnp.NPY_BOOL, 0)
        cdef cnp.ndarray codes = cnp.PyArray_EMPTY(2 - first, shape + first, cnp.NPY_INT64, 0)
        cdef const double *T_data = _data(poses)
        cdef const double *r = _data(ref)
        cdef const double *B = _data(base)
        cdef const double *E = _data(tool)
        cdef double *s = _data(solutions)
        cdef unsigned char *f = <unsigned char *> cnp.PyArray_DATA(flags)
        cdef cnp.int64_t *c = <cnp.int64_t *> cnp.PyArray_DATA(codes)
        if single:  # one pose: not worth releasing the GIL for
            self._all_poses(1, T_data, r, stride, B, E, s, f, c)
        else:
            with nogil:
                self._all_poses(poses_count, T_data, r, stride, B, E, s, f, c)
        return solutions, flags, codes

    cdef void _all_poses(self, Py_ssize_t poses_count, const double *T_data, const double *r,
                         Py_ssize_t stride, const double *B, const double *E, double *s,
                         unsigned char *f, cnp.int64_t *c) noexcept nogil:
        """The loop of :meth:`all` over ``poses_count`` poses (see there): each pose's
        branches into ``s``, their validity into ``f`` and their configuration into ``c``."""
        cdef Py_ssize_t k, i, size, n = self.n, m = self.branches
        cdef double valid[CHUNK * MAX_BRANCHES]
        cdef double status[CHUNK * MAX_BRANCHES]
        cdef double references[CHUNK * MAX_JOINTS]
        cdef double turns[CHUNK * MAX_JOINTS]
        cdef const double *reference
        cdef bint batch = self.has_batch and poses_count >= 4
        k = 0
        while k < poses_count:
            if batch:
                size = min(<Py_ssize_t> CHUNK, poses_count - k)
                self._references(size, r + stride * k, stride, references, turns)
                self._solve_batch(size, T_data + 16 * k, references, B, E, s + m * n * k, valid,
                                  status)
                reference = references
            else:
                size = 1
                reference = self._reduce(r + stride * k, references, turns)
                self._solve(T_data + 16 * k, reference, B, E, s + m * n * k, valid, status)
            for i in range(size):
                self._limit(s + m * n * (k + i), valid + m * i, status + m * i,
                            reference + n * i, turns + n * i)
            self._check(size, s + m * n * k, valid, T_data + 16 * k, B, E)
            for i in range(size * m):
                f[m * k + i] = valid[i] != 0.0
                c[m * k + i] = <cnp.int64_t> status[i]
            k += size

    cdef inline void _limit(self, double *s, double *valid, double *status,
                            const double *reference, const double *turns) noexcept nogil:
        """One pose of :meth:`all` after the kernel: its branches ``s`` after the joint limits
        (:func:`_limits`), the reference's turns added to the valid ones (endless joints)."""
        cdef Py_ssize_t b, n = self.n
        cdef unsigned char reachable
        _limits(self.branches, n, s, valid, status, reference, self.low, self.high,
                self.revolute, self.a5_bit, &reachable, _FOUR_LANES)
        for b in range(self.branches):
            if valid[b] != 0.0:
                self._add_turns(s + n * b, turns)

    cdef void _check(self, Py_ssize_t size, const double *s, double *valid, const double *T,
                     const double *B, const double *E) noexcept nogil:
        """The FK check of :meth:`all` on ``size`` poses (T, 16 each) after the limits: a valid
        branch whose FK does not reproduce its pose within IK_TOLERANCE (rotation and position
        entries) becomes invalid. The valid branches of the poses are checked together, by one
        call of the batch fkine kernel where the solver has it (the same values as one call
        per branch: the batch kernels equal their single-state kernels bit for bit)."""
        cdef Py_ssize_t i, b, count = 0, n = self.n, m = self.branches
        cdef double q[CHUNK * MAX_BRANCHES * MAX_JOINTS]
        cdef double poses[CHUNK * MAX_BRANCHES * 16]
        cdef Py_ssize_t owner[CHUNK * MAX_BRANCHES]
        if not self.verify:
            return
        for b in range(size * m):
            if valid[b] != 0.0:
                for i in range(n):
                    q[n * count + i] = s[n * b + i]
                owner[count] = b
                count += 1
        self._forward(count, q, B, E, poses)
        for b in range(count):
            if not _matches(poses + 16 * b, T + 16 * (owner[b] // m)):
                valid[owner[b]] = 0.0


cdef class Bound:
    """A :class:`Solver` with a robot's base and tool (checked here, so that a frame the C
    would misread fails when the object is made; each call checks them again, in compiled
    code, as the Solver's own methods do): :meth:`solution` and :meth:`all` take only the
    poses and the reference, so that a :class:`~kr16_models.robot.Robot` can call them as its
    ``ikine`` and ``ikine_all`` with no Python function in between (it makes a new one when
    its base or tool changes).
    ``all_result``: the tuple subclass :meth:`all` returns (``AllSolutions``)."""

    cdef Solver solver
    cdef cnp.ndarray base, tool
    cdef object all_result

    def __init__(self, Solver solver not None, cnp.ndarray base, cnp.ndarray tool,
                 all_result):
        solver._check_frames(base, tool)
        if solver.result is None:
            raise ValueError("solver: made without result=")
        if not (isinstance(all_result, type) and issubclass(all_result, tuple)):
            raise TypeError(f"all_result: expected a tuple subclass, got {all_result!r}")
        self.solver, self.base, self.tool, self.all_result = solver, base, tool, all_result

    def solution(self, T, q_ref=None):
        """The valid solution nearest ``q_ref`` for the pose(s) ``T``, as
        :func:`kr16_models.ikine.ikine` returns it (:meth:`Solver.solution` with this
        object's base and tool)."""
        return self.solver._nearest(T, q_ref, self.base, self.tool, False, True)

    def all(self, T, q_ref=None):
        """Every solution within the joint limits for the pose(s) ``T``, as
        :func:`kr16_models.ikine.ikine_all` returns it (:meth:`Solver.all` with this object's
        base and tool)."""
        return tuple_of_type(self.all_result, self.solver._all(T, q_ref, self.base, self.tool))
