"""Timing of the compiled KR16 kernels against Pinocchio and the numpy reference.

Run from the repository root::

    .venv/bin/python benchmarks/bench.py [--quick] [--models fkine,jacob0,...]

For each model it prints the time per call from Python (kr16_models, Pinocchio on the same arm,
the numpy reference; ours also with ``out=`` and beside the floor, a compiled call that parses
the same arguments and does nothing), the time per state of kr16_models's batch call, and the speed-up of a
batch split over two threads, each beside its target, and, for a batch figure short of its
target, the operations per cycle it reaches. The ``lanes`` section times the batches at the
CPU's width (eight states per vector with AVX-512, four with AVX2) against the same batches one
state at a time, and against four per vector where the CPU takes eight. The ``ikine`` section times the closed-form
inverse kinematics (all solutions) beside the numeric solver and, if it is installed,
roboticstoolbox-python's ``ikine_LM`` on the same arm. With ``--avx2``, on a CPU with AVX-512,
both sides run as on a CPU with AVX2 and no AVX-512 (:func:`avx2_environment`, and Pinocchio's
loop compiled without AVX-512). See ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
import timeit
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

#: The checkout: the package is imported from it (its extensions built in place), and the
#: operation counts and atan2 calls are read from its generated/ sources.
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import kr16_models  # noqa: E402
from kr16_models import KR16  # noqa: E402
from kr16_models._checks import no_op  # noqa: E402
from kr16_models.ikine import ikine_path  # noqa: E402
from kr16_models.interop.pinocchio import TOOL_FRAME, build_pinocchio_model, pin_fkine  # noqa: E402
from kr16_models.reference import dynamics as refd  # noqa: E402
from kr16_models.reference import kinematics as refk  # noqa: E402
from kr16_models.simulation import simulate  # noqa: E402
from libmvec_floor import atan2_call_seconds, atan2_calls_per_state  # noqa: E402
from pinocchio_cpp import PinocchioLoop, aligned_model, loop_binary  # noqa: E402

#: Batch sizes of the per-state timing of kr16_models's batch call.
BATCH_SIZES = (10_000, 100_000)
#: States of the Python loop over Pinocchio calls.
PINOCCHIO_LOOP = 10_000
#: States of the threaded batch, split into 1 and 2 chunks.
THREADED_BATCH = 200_000
#: Target speed-up of 2 threads over 1 on the threaded batch.
THREADS_FASTER_BY = 1.8
#: Random states compared before timing.
CHECK_STATES = 10
#: glibc's tunable that takes AVX-512 out of the CPU features its functions dispatch on
#: (memcpy and the string functions; which of libmvec's variants serves a call).
GLIBC_WITHOUT_AVX512 = "glibc.cpu.hwcaps=-AVX512F,-AVX512DQ,-AVX512BW,-AVX512VL,-AVX512CD"
#: Scale (N m) of the uniform random torques given to accel.
TAU_SCALE = 100.0
#: Inverse kinematics targets: all solutions per pose in a batch (ns), per call from Python (µs).
IKINE_MAX_NS = 500
IKINE_MAX_US = 1.5
#: Poses of the numeric solvers' timing loops (each call takes tens of µs or more), and the
#: spread (rad, normal) of their starting configurations around the true one.
NUMERIC_POSES = 50
NUMERIC_START_SPREAD = 0.1
#: Poses of the timed ikine_path.
PATH_POSES = 10_000


@dataclass(frozen=True)
class Case:
    """One model, as each implementation is called.

    Attributes
    ----------
    name : str
        The :class:`~kr16_models.Robot` method.
    args : str
        Its state arguments, comma-separated (names from ``q, qd, qdd, tau``).
    pin : str
        The Pinocchio statement that is timed.
    ref : str
        The numpy reference call.
    faster_by : float
        Target of Pinocchio time / ours per call (1: strictly faster than Pinocchio).
    max_ns : float
        Target time per state in a batch (ns).
    check : str, optional
        Pinocchio expression comparable to ours, when it differs from ``pin``.
    remark : str, optional
        Printed under the table.
    """

    name: str
    args: str
    pin: str
    ref: str
    faster_by: float
    max_ns: float
    check: str | None = None
    remark: str = ""


NO_FRICTION = "Pinocchio has no joint friction; ours adds friction_torque(qd)"
#: Pinocchio's model has RZ joints, the axis signs S folded into its coordinates: its states
#: are ``q_p = S q`` (and so on), its results mapped back in the checks (``S tau``, ``S M S``).
CASES = (
    Case("fkine", "q",
         "pin.forwardKinematics(pm, pd, q_p); pin.updateFramePlacement(pm, pd, tool).homogeneous",
         "refk.fkine(model, q)", 4.0, 200, check="pin_fkine(pm, pd, q_p)"),
    Case("jacob0", "q", "pin.computeFrameJacobian(pm, pd, q_p, tool, LWA)",
         "refk.jacob0(model, q)", 4.0, 300,
         check="pin.computeFrameJacobian(pm, pd, q_p, tool, LWA) * S",
         remark="LWA = pin.LOCAL_WORLD_ALIGNED (the tool-point Jacobian in world axes)"),
    Case("jacobe", "q", "pin.computeFrameJacobian(pm, pd, q_p, tool, LOCAL)",
         "refk.jacobe(model, q)", 1.0, 300,
         check="pin.computeFrameJacobian(pm, pd, q_p, tool, LOCAL) * S"),
    Case("inertia", "q", "pin.crba(pm, pd, q_p)", "refd.inertia(model, q)", 4.0, 330,
         check="S[:, None] * pin.crba(pm, pd, q_p) * S",
         remark="pin.crba's Python binding returns the full symmetric M (the check compares all "
                "n*n entries), so no symmetrisation is timed"),
    Case("coriolis", "q, qd", "pin.computeCoriolisMatrix(pm, pd, q_p, qd_p)",
         "refd.coriolis_matrix(model, q, qd)", 4.0, 1300,
         check="S[:, None] * pin.computeCoriolisMatrix(pm, pd, q_p, qd_p) * S",
         remark="reference: Christoffel symbols of M by central finite differences"),
    Case("gravload", "q", "pin.computeGeneralizedGravity(pm, pd, q_p)", "refd.gravload(model, q)",
         4.0, 390, check="S * pin.computeGeneralizedGravity(pm, pd, q_p)"),
    Case("rne", "q, qd, qdd", "pin.rnea(pm, pd, q_p, qd_p, qdd_p)", "refd.rne(model, q, qd, qdd)",
         4.0, 600, check="S * pin.rnea(pm, pd, q_p, qd_p, qdd_p) + refd.friction_torque(model, qd)",
         remark=f"{NO_FRICTION}: the check adds it to rnea, the timing does not"),
    Case("accel", "q, qd, tau", "pin.aba(pm, pd, q_p, qd_p, tau_p)", "refd.accel(model, q, qd, tau)",
         4.0, 1200,
         check="S * pin.aba(pm, pd, q_p, qd_p, S * (tau - refd.friction_torque(model, qd)))",
         remark=f"{NO_FRICTION}: the check gives aba tau - friction, the timing tau"),
)
#: Target per call from Python, with out=: Pinocchio's time / ours.
OUT_FASTER_BY = 4.0
#: Target of Pinocchio's compiled C++ loop time / ours per state in a batch.
BATCH_FASTER_BY = 6.0
#: Agreement with Pinocchio's C++ loop required before its figures are printed (absolute).
LOOP_AGREEMENT = 1e-9
#: States per vector of the four-lane vector path (kernel_math.h, AVX2), whose libmvec atan2
#: the lanes section times alone; a CPU with AVX-512 takes eight per vector.
LANES = 4
#: Target of the vector path's batch against the same batch one state at a time (the
#: single-state kernel in a loop, KERNEL_MATH_LANES=1), for the models Pinocchio does not have.
LANES_FASTER_BY = 2.0
#: The batch calls timed both ways: (label, statement, target or None).
LANE_CASES = (
    ("fkine", "robot.fkine(q, out=result)", None),
    ("jacob0", "robot.jacob0(q, out=result)", None),
    ("jacobe", "robot.jacobe(q, out=result)", None),
    ("inertia", "robot.inertia(q, out=result)", None),
    ("coriolis", "robot.coriolis(q, qd, out=result)", None),
    ("gravload", "robot.gravload(q, out=result)", None),
    ("rne", "robot.rne(q, qd, qdd, out=result)", None),
    ("accel", "robot.accel(q, qd, tau, out=result)", None),
    ("regressor", "robot.regressor(q, qd, qdd, out=result)", LANES_FASTER_BY),
    ("ikine kernel", "kernel(T16, q, *shared)", LANES_FASTER_BY),
)


def folded(name: str) -> str:
    """The Pinocchio statement on the unaligned model: its states are the axis values."""
    import re

    return re.sub(r"\b(q|qd|qdd|tau)_p\b", r"\1", name).replace("pm, pd", "pmu, pdu")


def median_time(stmt, namespace, budget, repeats):
    """Median time of one execution of a statement.

    Parameters
    ----------
    stmt : str
        Python statement, run by :class:`timeit.Timer` with ``time.perf_counter``.
    namespace : dict
        Its global names.
    budget : float
        Least duration (s) of one timed loop; the number of executions per loop follows.
    repeats : int
        Timed loops; the median is returned.

    Returns
    -------
    float
        Seconds per execution.
    """
    return median_times({None: stmt}, namespace, budget, repeats)[None]


def median_times(statements, namespace, budget, repeats):
    """Median time of one execution of each statement, the statements timed in turn
    (:func:`times_in_turn`).

    Returns
    -------
    dict
        ``{label: seconds per execution}``.
    """
    return {label: statistics.median(times)
            for label, times in times_in_turn(statements, namespace, budget, repeats).items()}


def calls_per_loop(timer, budget):
    """The number of executions of ``timer``'s statement that last about ``budget`` seconds,
    found by doubling from one until they last an eighth of it (also the warm-up)."""
    number = 1
    while (elapsed := timer.timeit(number)) < budget / 8:
        number *= 2
    return max(1, round(number * budget / elapsed))


def times_in_turn(statements, namespace, budget, repeats, measured=None):
    """The time of one execution of each statement in each of ``repeats`` rounds, the
    statements timed in turn.

    Each timed loop of one statement is followed by one of the next, round after round, so
    that a change of the machine's speed while they run (another tenant of a shared machine)
    weighs on all of them alike, and their ratios, which the tables report, stay fair.

    Parameters
    ----------
    statements : dict
        ``{label: Python statement}``, each run by :class:`timeit.Timer` with
        ``time.perf_counter``.
    namespace : dict
        Their global names.
    budget : float
        Least duration (s) of one timed loop; the number of executions per loop follows.
    repeats : int
        Timed loops of each statement (rounds).
    measured : dict, optional
        ``{label: function(budget)}``: work that times itself (a compiled loop in another
        process), one call per round after the statements, returning its seconds per
        execution.

    Returns
    -------
    dict
        ``{label: [seconds per execution, one per round]}``, the statements' labels first.
    """
    measured = measured or {}
    timers, numbers = {}, {}
    for label, stmt in statements.items():
        timer = timers[label] = timeit.Timer(stmt, timer=time.perf_counter, globals=namespace)
        numbers[label] = calls_per_loop(timer, budget)
    for work in measured.values():                                 # its warm-up
        work(budget / 8)
    loops = {label: [] for label in [*statements, *measured]}
    for _ in range(repeats):
        for label, timer in timers.items():
            loops[label].append(timer.timeit(numbers[label]) / numbers[label])
        for label, work in measured.items():
            loops[label].append(work(budget))
    return loops


def states(robot, count, rng):
    """Random states within the limits: q, qd (|qd| <= qd_max), qdd (<= qdd_max), tau.

    Parameters
    ----------
    robot : Robot
    count : int
    rng : numpy.random.Generator

    Returns
    -------
    dict
        ``q, qd, qdd, tau``, each of shape ``(count, n)``.
    """
    shape = (count, robot.n)
    return {"q": robot.random_q(count, rng),
            "qd": rng.uniform(-1, 1, shape) * robot.qd_max,
            "qdd": rng.uniform(-1, 1, shape) * robot.qdd_max,
            "tau": rng.uniform(-TAU_SCALE, TAU_SCALE, shape)}


def avx2_environment():
    """The variables under which this process and its children run as on a CPU with AVX2 and
    no AVX-512 (``--avx2``): the batch kernels four states per vector (KERNEL_MATH_LANES=4),
    glibc's dispatch without AVX-512 (GLIBC_TUNABLES) and numpy's without its AVX-512 targets
    (NPY_DISABLE_CPU_FEATURES), each added to what the environment already asks."""
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__
    except ImportError:  # numpy 1.x
        from numpy.core._multiarray_umath import __cpu_dispatch__

    def joined(name, separator, words):
        present = os.environ.get(name, "").split(separator)
        return separator.join(filter(None, present + [w for w in words if w not in present]))

    numpy_avx512 = [target for target in __cpu_dispatch__
                    if "AVX512" in target or target == "X86_V4"]
    return {"KERNEL_MATH_LANES": "4",
            "GLIBC_TUNABLES": joined("GLIBC_TUNABLES", ":", [GLIBC_WITHOUT_AVX512]),
            "NPY_DISABLE_CPU_FEATURES": joined("NPY_DISABLE_CPU_FEATURES", " ", numpy_avx512)}


def zmm_instructions(binary):
    """How many instructions of ``binary`` use a 512-bit register (``objdump -d``), or None
    without objdump."""
    objdump = shutil.which("objdump")
    if objdump is None:
        return None
    listing = subprocess.run([objdump, "-d", "--no-show-raw-insn", str(binary)],
                             capture_output=True, text=True, check=True).stdout
    return sum("%zmm" in line for line in listing.splitlines())


def machine():
    """CPU model name and the vector extensions the kernels use (Linux: /proc/cpuinfo), else
    ``platform.processor()``."""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            lines = cpuinfo.readlines()
        name = next(line.split(":", 1)[1].strip() for line in lines
                    if line.startswith("model name"))
    except (OSError, StopIteration):
        return platform.processor() or "unknown CPU"
    flags = next((set(line.split(":", 1)[1].split()) for line in lines
                  if line.startswith("flags")), set())
    vector = ("AVX-512 (F, DQ)" if {"avx512f", "avx512dq"} <= flags
              else "AVX2, no AVX-512" if "avx2" in flags else "no AVX2")
    return f"{name} ({vector})"


def verdict(met):
    """``"met"`` or ``"NOT met"``."""
    return "met" if met else "NOT met"


def run_chunks(pool, method, parts):
    """Call ``method(*part)`` for each part on the threads of ``pool``; return the results."""
    return list(pool.map(lambda part: method(*part), parts))


def writing_into(method):
    """``call(arguments, out)``, which is ``method(*arguments, out=out)``."""
    def call(arguments, out):
        return method(*arguments, out=out)
    return call


def chunk_call(work, into):
    """``work(arguments, out)`` called as the threads rows call a batch chunk: ``call(*arguments)``
    (``out`` None), or ``call(arguments, out)`` with ``into``."""
    if into:
        return work
    return lambda *arguments: work(arguments, None)


def moving_memory(result_tail, into):
    """The memory traffic of a batch chunk and nothing else, called as :func:`chunk_call`
    makes it: it reads every input array once (its sum) and writes a result of the batch's
    shape (``result_tail``: the shape of one state's result), a new one (``np.full``, which
    allocates as the batch does: the same page faults) or ``out`` (``out.fill``). Timed split
    as the batch is, it gives the speed-up that this machine's memory allows a batch moving
    those bytes."""
    def work(arguments, out):
        for array in arguments:
            array.sum()
        if out is None:
            return np.full((len(arguments[0]), *result_tail), 1.0)
        out.fill(1.0)
    return chunk_call(work, into)


#: States per np.sin pass over COMPUTE_VALUES doubles in :func:`computing_alone`.
STATES_PER_PASS = 2000
#: Doubles of the array that :func:`computing_alone` passes over (256 KB: in a core's L2).
COMPUTE_VALUES = 32768


def computing_alone(into):
    """Arithmetic and nothing else, as much per chunk as the chunk has states, called as
    :func:`chunk_call` makes it: it only counts the chunk's states, then runs ``np.sin`` over
    a private array held in the core's L2 (``COMPUTE_VALUES`` doubles) once per
    ``STATES_PER_PASS`` states. numpy releases the GIL in the pass. Timed split as the batch
    is, it gives the speed-up this machine's two CPUs give work that moves no memory: what the
    other tenants of a shared machine leave of the second CPU."""
    def work(arguments, out):
        values = np.linspace(0.0, 1.0, COMPUTE_VALUES)
        for _ in range(max(1, len(arguments[0]) // STATES_PER_PASS)):
            np.sin(values, out=values)
    return chunk_call(work, into)


def bench(case, robot, namespace, batches, pool, budget, repeats):
    """Check one model against Pinocchio and the reference, then time it and print its table.

    Parameters
    ----------
    case : Case
    robot : Robot
    namespace : dict
        Names used by the statements (``robot, model, pm, pd, tool, pin, refk, refd, ...``).
    batches : dict
        ``{N: states(robot, N)}`` for the batch sizes, the loop and the threaded batch.
    pool : ThreadPoolExecutor
        Two workers.
    budget : float
        Least duration (s) of one timed loop.
    repeats : int
        Timed loops per figure (median).
    """
    print(f"\n== {case.name}({case.args}) ==")
    if not hasattr(robot, case.name):
        print(f"not available: Robot has no method {case.name!r} in this build; skipped")
        return
    ours = f"robot.{case.name}({case.args})"
    names = [name.strip() for name in case.args.split(",")]
    checked = batches[CHECK_STATES]
    pin_error = ref_error = 0.0
    S = namespace["S"]

    def with_folded(values):
        """The states and Pinocchio's folded ones (``q_p = S q``, ...)."""
        return {**values, **{f"{name}_p": S * value for name, value in values.items()}}

    for i in range(CHECK_STATES):
        single = {**namespace, **with_folded({name: checked[name][i] for name in names})}
        value = eval(ours, single)
        pin_error = max(pin_error, np.abs(value - eval(case.check or case.pin, single)).max())
        ref_error = max(ref_error, np.abs(value - eval(case.ref, single)).max())
    print(f"check on {CHECK_STATES} states: max |ours - Pinocchio| = {pin_error:.1e}, "
          f"max |ours - reference| = {ref_error:.1e}")

    # With the description's constants the robot calls the kernel specialised on them, if one
    # was generated; "general" holds them a hair off, so it runs the kernel that takes them at
    # run time.
    specialised = case.name in robot.specialised
    general = f"general.{case.name}({case.args})"
    ours_label = "kr16_models, specialised" if specialised else "kr16_models"
    statements = [(ours_label, ours)]
    if specialised:
        statements.append(("kr16_models, constants at run time", general))
    # Per call only: the same calls writing into a preallocated result (out=), and the floor
    # under any compiled call, one that parses the same arguments and does nothing.
    with_out = [(f"{label}, with out=", f"{stmt[:-1]}, out=result)") for label, stmt in statements]
    floor = ("floor: compiled no-op, same arguments", f"no_op({case.args}, out=result)")
    pinocchio = [("Pinocchio", case.pin), ("Pinocchio, RevoluteUnaligned joints", folded(case.pin)),
                 ("numpy reference", case.ref)]
    single = {**namespace, **with_folded({name: checked[name][0].copy() for name in names})}
    single["result"] = np.empty_like(eval(ours, single))
    single["no_op"] = no_op
    seconds = median_times(dict(statements + with_out + [floor] + pinocchio), single, budget,
                           repeats)
    ratio = seconds["Pinocchio"] / seconds[ours_label]
    met = ratio > 1.0 if case.faster_by == 1.0 else ratio >= case.faster_by
    target = ("faster than Pinocchio" if case.faster_by == 1.0
              else f">= {case.faster_by:g}x faster than Pinocchio")
    print(f"{'per call from Python':<50}{'µs':>10}{'/ ours':>10}   target")
    for label, value in seconds.items():
        line = f"  {label:<48}{value * 1e6:>10.3f}"
        if label != ours_label:
            line += f"{value / seconds[ours_label]:>10.2f}"
        if label == "Pinocchio":
            line += f"   {target}: {verdict(met)}"
        print(line)
    for label, _ in with_out:
        ratio = seconds["Pinocchio"] / seconds[label]
        print(f"  Pinocchio / ({label}): {ratio:.2f}x   >= {OUT_FASTER_BY:g}x: "
              f"{verdict(ratio >= OUT_FASTER_BY)}; above the floor by "
              f"{(seconds[label] - seconds[floor[0]]) * 1e9:.0f} ns")

    print(f"{'per state in a batch':<46}{'ns':>10}{'C++ / ours':>12}   target")
    for count in BATCH_SIZES:
        batch = {**namespace, **{name: batches[count][name] for name in names}}
        batch["result"] = np.empty_like(eval(ours, batch))
        # Each batch with a new result (its pages touched first by the kernel) and, like
        # Pinocchio's loop, into a preallocated one (out=). Pinocchio's C++ loop on the same
        # states is timed in turn with them, one loop each per round: ours the median of the
        # rounds, Pinocchio's its fastest pass over the states in any round (at its best).
        rows = {label: stmt for pair in statements[:2 if specialised else 1]
                for label, stmt in (pair, (f"{pair[0]}, out=", f"{pair[1][:-1]}, out=result)"))}
        loop = namespace["loops"][count]
        rounds = times_in_turn(rows, batch, budget, repeats, {
            "Pinocchio C++ loop": lambda seconds: loop.seconds_per_state(case.name, seconds)})
        loop_ns = min(rounds.pop("Pinocchio C++ loop")) * 1e9
        for label, times in rounds.items():
            ns = statistics.median(times) / count * 1e9
            stmt = rows[label]
            label = label.replace("kr16_models, ", "") if specialised else label
            ratio = loop_ns / ns
            print(f"  {f'{label}, N = {count}':<44}{ns:>10.0f}{ratio:>12.2f}   "
                  f">= {BATCH_FASTER_BY:g}x the C++ loop: {verdict(ratio >= BATCH_FASTER_BY)}; "
                  f"<= {case.max_ns:g} ns: {verdict(ns <= case.max_ns)}")
            general_row = stmt.startswith(general[:-1]) or not specialised
            if general_row and ratio < BATCH_FASTER_BY:
                print(f"    {operations_per_cycle(robot, case.name, ns)}")
        print(f"  {f'Pinocchio C++ loop, N = {count}':<44}{loop_ns:>10.0f}")
    folded_names = [f"{name}_p" for name in names]
    loop = {**namespace, "states": list(zip(*(S * batches[PINOCCHIO_LOOP][n] for n in names)))}
    seconds = median_time(f"for {', '.join(folded_names)}, in states: {case.pin}", loop, budget,
                          repeats)
    print(f"  {f'Pinocchio, Python loop, N = {PINOCCHIO_LOOP}':<44}"
          f"{seconds / PINOCCHIO_LOOP * 1e9:>10.0f}")

    # Threads: each chunk with a new result, then each into its rows of one preallocated
    # result (out=), which leaves out the first touch of the result's pages (page faults).
    method = getattr(robot, case.name)
    whole = eval(ours, {**namespace, **{n: batches[THREADED_BATCH][n] for n in names}})
    for label, into in (("", False), (", out=", True)):
        threaded = {"run_chunks": run_chunks, "pool": pool,
                    "batch": writing_into(method) if into else method,
                    "memory": moving_memory(whole.shape[1:], into),
                    "compute": computing_alone(into)}
        for chunks in (1, 2):
            columns = [np.array_split(batches[THREADED_BATCH][n], chunks) for n in names]
            parts = list(zip(*columns))
            if into:
                parts = list(zip(parts, np.array_split(whole, chunks)))
            threaded[f"parts{chunks}"] = parts
        # The batch, its memory traffic alone and arithmetic alone, one chunk and two, timed
        # in turn.
        times = median_times({(call, chunks): f"run_chunks(pool, {call}, parts{chunks})"
                              for call in ("batch", "memory", "compute") for chunks in (1, 2)},
                             threaded, budget, repeats)
        speed_up = times["batch", 1] / times["batch", 2]
        memory = times["memory", 1] / times["memory", 2]
        compute = times["compute", 1] / times["compute", 2]
        print(f"threads{label}, N = {THREADED_BATCH}: 1 chunk "
              f"{times['batch', 1] / THREADED_BATCH * 1e9:.1f} ns/state, 2 chunks on 2 threads "
              f"{times['batch', 2] / THREADED_BATCH * 1e9:.1f} ns/state, speed-up {speed_up:.2f}x   "
              f">= {THREADS_FASTER_BY:g}x: {verdict(speed_up >= THREADS_FASTER_BY)}")
        print(f"  its memory traffic alone (inputs read, result written{label}): 1 chunk "
              f"{times['memory', 1] / THREADED_BATCH * 1e9:.1f} ns/state, 2 chunks "
              f"{times['memory', 2] / THREADED_BATCH * 1e9:.1f} ns/state, speed-up {memory:.2f}x")
        print(f"  arithmetic alone (np.sin in the L2, as much per chunk as it has states): "
              f"speed-up {compute:.2f}x")
    print(f"Pinocchio timed: {case.pin}")
    if case.remark:
        print(f"note: {case.remark}")


def clock_ghz():
    """The CPU clock (GHz) that /proc/cpuinfo reports (Linux), else NaN."""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            return next(float(line.split(":", 1)[1]) for line in cpuinfo
                        if line.startswith("cpu MHz")) / 1e3
    except (OSError, StopIteration, ValueError):
        return float("nan")


def operations_per_cycle(robot, kernel, ns):
    """What a batch figure short of its target reaches: the general kernel's operations per
    state (SymPy's count after CSE, from the manifest), the cycles per state at the reported
    clock, and the operations per cycle, also per lane of a vector."""
    manifest = ROOT / "generated" / robot.name / "manifest.json"
    try:
        operations = json.loads(manifest.read_text())["kernels"][kernel]["operations"]
    except (OSError, KeyError, ValueError):
        return f"operations per cycle: no manifest entry for {kernel} in {manifest}"
    cycles = ns * clock_ghz()
    lanes = robot._kernels.batch_lanes()
    return (f"{operations} operations per state in {cycles:.0f} cycles at {clock_ghz():.2f} "
            f"GHz: {operations / cycles:.2f} per cycle, {operations / cycles / lanes:.2f} vector "
            f"instructions of {lanes} lanes per cycle (no FMA: lanes equal the scalar "
            "kernel bit for bit; sin/cos calls and spills of the intermediates beside)")


def off_nominal():
    """The KR16 with its constants a hair off (parameters 4 ulps, tool 1 nm), so that it runs
    the general kernels, which take them at run time."""
    general = KR16()
    general.parameters = general.parameters * (1 + 4 * np.finfo(float).eps)
    nanometre = np.eye(4)
    nanometre[2, 3] = 1e-9
    general.tool = nanometre
    return general


class LaneBatches:
    """The :data:`LANE_CASES` batches, general kernels and specialised, on ``count`` random
    states (the same in every process: a fixed seed), each timed one loop at a time.

    ``lanes``: the states per vector of this process's batches. The keys are
    ``"general fkine"``, ``"specialised fkine"``, ...
    """

    def __init__(self, count=BATCH_SIZES[0]):
        robot = KR16()
        self.count, self.lanes = count, robot._kernels.batch_lanes()
        values = states(robot, count, np.random.default_rng(20261216))
        values["T16"] = robot.fkine(values["q"]).reshape(count, 16)
        self.timers, self.numbers = {}, {}
        for kind, arm in (("general", off_nominal()), ("specialised", robot)):
            shared = (arm.base, arm.tool)
            kernel = arm._kernels.ikine
            if kind == "specialised" and "ikine" in arm.specialised:
                kernel, shared = arm._kernels.ikine_nominal, ()
            for label, stmt, _ in LANE_CASES:
                namespace = {**values, "robot": arm, "kernel": kernel, "shared": shared}
                if label != "ikine kernel":
                    namespace["result"] = eval(stmt.replace(", out=result", ""), namespace)
                self.timers[f"{kind} {label}"] = timeit.Timer(stmt, timer=time.perf_counter,
                                                              globals=namespace)

    def seconds_per_state(self, key, budget):
        """One timed loop of the batch ``key`` lasting at least ``budget`` seconds (the number
        of calls per loop set at its first loop, which is also its warm-up); the seconds per
        state."""
        timer = self.timers[key]
        if key not in self.numbers:
            self.numbers[key] = calls_per_loop(timer, budget)
        number = self.numbers[key]
        return timer.timeit(number) / number / self.count


def serve_lanes(count):
    """:class:`LaneBatches` in a child interpreter: prints its lanes, then, for each line
    ``<key>\t<budget>`` of its standard input, the seconds per state of one timed loop."""
    batches = LaneBatches(count)
    print(batches.lanes, flush=True)
    for line in sys.stdin:
        key, budget = line.rstrip("\n").split("\t")
        print(repr(batches.seconds_per_state(key, float(budget))), flush=True)


def bench_lanes(budget, repeats):
    """The batches at this process's width (8 states per vector with AVX-512, 4 with AVX2)
    against the same batches one state at a time (in a child interpreter started with
    KERNEL_MATH_LANES=1: the single-state kernels in a loop, the batch kernels as they were
    before the vector path), and, where this process takes eight, at four per vector (a child
    with KERNEL_MATH_LANES=4). The children stay running (:func:`serve_lanes`), and each batch
    is timed in turn on every side, one loop each per round, so that the machine's speed
    changing meanwhile weighs on all alike; each figure is the median over the rounds."""
    count = BATCH_SIZES[0]
    here = LaneBatches(count)
    width = here.lanes
    print(f"\n== batch kernels: {width} states per vector against one at a time, N = {count} ==")
    script = (f"import sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r})\n"
              f"import bench\nbench.serve_lanes({count!r})\n")
    children = {}
    try:
        for lanes in ["1"] + (["4"] if width > LANES else []):
            child = children[lanes] = subprocess.Popen(
                [sys.executable, "-c", script], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                text=True, env={**os.environ, "KERNEL_MATH_LANES": lanes})
            started = child.stdout.readline().strip()
            if started != lanes:
                print(f"the KERNEL_MATH_LANES={lanes} child did not start with {lanes} lanes "
                      f"(it answered {started!r})")
                return

        def child_loop(lanes, key):
            child = children[lanes]
            child.stdin.write(f"{key}\t{budget!r}\n")
            child.stdin.flush()
            answer = child.stdout.readline()
            try:
                return float(answer)
            except ValueError:
                raise RuntimeError(f"the KERNEL_MATH_LANES={lanes} child failed on {key} "
                                   f"(its error above)") from None

        keys = list(here.timers)
        rounds = {side: {key: [] for key in keys} for side in ["here", *children]}
        rounds_atan2 = []
        for _ in range(repeats):
            for key in keys:
                rounds["here"][key].append(here.seconds_per_state(key, budget))
                for lanes in children:
                    rounds[lanes][key].append(child_loop(lanes, key))
            if width == LANES:
                rounds_atan2.append(atan2_call_seconds())
    finally:
        for child in children.values():
            child.stdin.close()
            child.wait()

    median = {side: {key: statistics.median(times) for key, times in side_rounds.items()}
              for side, side_rounds in rounds.items()}
    here, one, four = median["here"], median["1"], median.get("4")
    print(f"lanes here: {width}, in the KERNEL_MATH_LANES=1 child: 1"
          + (", in the KERNEL_MATH_LANES=4 child: 4" if four else ""))
    print(f"{'per state in a batch (ns)':<34}{'one/state':>10}"
          + (f"{'4/vector':>10}" if four else "") + f"{f'{width}/vector':>10}"
          + f"{'speed-up':>10}" + (f"{f'{width} vs 4':>10}" if four else "") + "   target")
    for kind in ("general", "specialised"):
        for label, _, target in LANE_CASES:
            key = f"{kind} {label}"
            speed_up = one[key] / here[key]
            line = (f"  {key:<32}{one[key] * 1e9:>10.0f}"
                    + (f"{four[key] * 1e9:>10.0f}" if four else "")
                    + f"{here[key] * 1e9:>10.0f}{speed_up:>10.2f}"
                    + (f"{four[key] / here[key]:>10.2f}" if four else ""))
            if target is not None:
                line += f"   >= {target:g}x: {verdict(speed_up >= target)}"
            print(line)
    if rounds_atan2:
        print_atan2_floor(statistics.median(rounds_atan2), one, here)
    else:
        print(f"  (the four-lane atan2 floor of the ikine kernel is shown where the batches "
              f"take {LANES} states per vector)")


def print_atan2_floor(call, one, here):
    """The part of the ikine kernel's batch that the vector lanes leave as it is: libmvec's
    four-lane atan2, ``call`` seconds per call (timed alone, median over the rounds of the
    lanes section), times the calls per state of each side (from the kernels' C sources), and
    the speed-up of the rest. ``one`` and ``here``: the lanes section's seconds per state."""
    robot = KR16()
    folder = ROOT / "generated" / robot.name
    print(f"  the ikine kernel's atan2: libmvec's four-lane call, {call * 1e9:.1f} ns timed alone, "
          f"the same calls per state on both sides (four values of one state, or one value of "
          f"four states):")
    for kind, name in (("general", "ikine"),
                       ("specialised", "ikine_nominal" if "ikine" in robot.specialised
                        else "ikine")):
        source = folder / f"{name}.c"
        if not source.exists():
            print(f"    {kind}: no generated source {source}")
            continue
        calls_one, calls_here = atan2_calls_per_state(source, LANES)
        key = f"{kind} ikine kernel"
        floor_one, floor_here = calls_one * call, calls_here * call
        rest_one, rest_here = one[key] - floor_one, here[key] - floor_here
        rest = f"{rest_one / rest_here:.2f}x" if rest_here > 0 else "n/a (atan2 is all of it)"
        print(f"    {kind} ({name}.c): {calls_one:g} / {calls_here:g} calls per state, "
              f"{floor_one * 1e9:.0f} / {floor_here * 1e9:.0f} ns of the {one[key] * 1e9:.0f} / "
              f"{here[key] * 1e9:.0f} ns per state; the rest {rest_one * 1e9:.0f} -> "
              f"{rest_here * 1e9:.0f} ns, {rest}")


def rtb_model(model):
    """The arm as a roboticstoolbox-python DHRobot (same DH rows, signs, base and tool), or
    None if the toolbox is not installed."""
    try:
        import roboticstoolbox as rtb
        from spatialmath import SE3
    except ImportError:
        return None
    link = rtb.RevoluteDH if model.convention == "standard" else rtb.RevoluteMDH
    links = [link(d=d, a=a, alpha=alpha, offset=theta, flip=bool(sign < 0), qlim=[low, high])
             for a, alpha, d, theta, sign, low, high in
             zip(model.a, model.alpha, model.d, model.theta, model.sign, model.q_min, model.q_max)]
    return rtb.DHRobot(links, name=model.name, base=SE3(model.base, check=False),
                       tool=SE3(model.tool, check=False))


def numeric_seconds(solve, poses, starts):
    """Mean time of ``solve(T, q0)`` over the poses (one call each, after one warm-up call) and
    the largest |fkine(q) - T| of the converged ones, with their count."""
    solve(poses[0], starts[0])
    results, start = [], time.perf_counter()
    for T, q0 in zip(poses, starts):
        results.append(solve(T, q0))
    return (time.perf_counter() - start) / len(poses), results


def bench_ikine_check(robot, T, q, budget, repeats):
    """What the forward-kinematics check of every returned solution costs: the solver
    robot.ikine and robot.ikine_all run beside one of the same kernels that skips the check
    (``_Limits.make_solver(check=False)``), nearest and all, one pose and a batch, timed
    alternately in the same process."""
    from kr16_models.ikine import _limits

    limits = _limits(robot)
    checked = limits.for_robot(robot)
    # The same solver but the check: same kernel and batch kernel, same A5 bit.
    unchecked = limits.make_solver(frames=checked is limits.solver, check=False)
    count = max(BATCH_SIZES)
    print("FK check of every returned solution (checked / unchecked solver):")
    for method in ("nearest", "all"):
        for label, poses, refs in (("one pose", T[0].copy(), q[0].copy()),
                                   (f"batch, N = {count}", T[:count], q[:count])):
            per = 1 if poses.ndim == 2 else len(poses)
            namespace = {"poses": poses, "refs": refs, "base": robot._base, "tool": robot._tool,
                         "checked": checked, "unchecked": unchecked}
            seconds = {name: value / per for name, value in median_times(
                {name: f"{name}.{method}(poses, refs, base, tool)"
                 for name in ("checked", "unchecked")}, namespace, budget, repeats).items()}
            print(f"  {f'{method}, {label}':<38}{seconds['checked'] * 1e9:>10.0f} ns checked, "
                  f"{seconds['unchecked'] * 1e9:.0f} ns unchecked: "
                  f"ratio {seconds['checked'] / seconds['unchecked']:.2f}")


def bench_ikine_limits(robot, T, q, budget, repeats):
    """robot.ikine_all over a batch with the joint limits four branches per vector against one
    value at a time (``ikine_select._four_lanes``), timed in turn; the two give the same bits
    (tests/test_ikine.py)."""
    from kr16_models import ikine_select
    if not ikine_select._four_lanes():
        print("joint limits four branches per vector: not available here (no AVX2, or "
              "KERNEL_MATH_PORTABLE=1)")
        return
    count = BATCH_SIZES[0]
    namespace = {"robot": robot, "T": T[:count], "q_ref": q[:count], "lanes": ikine_select._four_lanes}
    try:
        seconds = median_times({four: f"lanes({four}); robot.ikine_all(T, q_ref)"
                                for four in (True, False)}, namespace, budget, repeats)
    finally:
        ikine_select._four_lanes(True)
    print(f"joint limits of robot.ikine_all, N = {count} (four branches per vector / one value "
          f"at a time):\n  {'per pose':<38}{seconds[True] / count * 1e9:>10.0f} ns four, "
          f"{seconds[False] / count * 1e9:.0f} ns one: ratio {seconds[False] / seconds[True]:.2f}")


def bench_ikine(robot, rng, budget, repeats):
    """Closed-form inverse kinematics: a check on random poses, then the timings per call and
    per pose in a batch beside their targets, and the numeric solvers on the same poses."""
    print("\n== ikine(T): closed-form inverse kinematics, all solutions ==")
    if not hasattr(robot, "ikine_all") or not hasattr(robot._kernels, "ikine"):
        print("not available: this build has no closed-form ikine kernel; skipped")
        return
    q = robot.random_q(max(BATCH_SIZES), rng)
    T = robot.fkine(q)
    solutions, valid, _ = robot.ikine_all(T[:CHECK_STATES * 100])
    index = np.nonzero(valid)
    error = np.abs(robot.fkine(solutions[index]) - T[index[0]]).max()
    print(f"check on {CHECK_STATES * 100} poses: {valid.sum(axis=1).mean():.2f} valid solutions "
          f"per pose, max |fkine(solution) - T| = {error:.1e}")

    kernel, base, tool = robot._kernels.ikine, robot.base, robot.tool
    nominal = getattr(robot._kernels, "ikine_nominal", None)
    single = {"kernel": kernel, "nominal": nominal, "robot": robot, "T": T[0].copy(),
              "T16": T[0].reshape(16).copy(), "q_ref": q[0].copy(), "base": base, "tool": tool}
    calls = (("compiled kernel, 8 branches", "kernel(T16, q_ref, base, tool)"),)
    if nominal is not None and "ikine" in robot.specialised:  # what robot.ikine runs
        calls += (("same, base and tool compiled in", "nominal(T16, q_ref)"),)
    calls += (
             ("robot.ikine_all (joint limits)", "robot.ikine_all(T, q_ref)"),
             ("robot.ikine (nearest valid)", "robot.ikine(T, q_ref)"))
    print(f"{'per call from Python':<48}{'µs':>10}   target")
    for label, stmt in calls:
        seconds = median_time(stmt, single, budget, repeats)
        print(f"  {label:<46}{seconds * 1e6:>10.3f}   <= {IKINE_MAX_US:g} µs: "
              f"{verdict(seconds * 1e6 <= IKINE_MAX_US)}")

    print(f"{'per pose in a batch':<48}{'ns':>10}")
    for count in BATCH_SIZES:
        batch = {"kernel": kernel, "nominal": nominal, "robot": robot, "T": T[:count],
                 "T16": T[:count].reshape(count, 16), "q_ref": q[:count], "base": base,
                 "tool": tool}
        for label, stmt in calls:
            ns = median_time(stmt, batch, budget, repeats) / count * 1e9
            print(f"  {f'{label}, N = {count}':<46}{ns:>10.0f}   <= {IKINE_MAX_NS:g} ns: "
                  f"{verdict(ns <= IKINE_MAX_NS)}")
    bench_ikine_check(robot, T, q, budget, repeats)
    bench_ikine_limits(robot, T, q, budget, repeats)
    # A path: the poses of a straight joint-space segment, each solved nearest the previous.
    path_q = q[0] + np.linspace(0.0, 1.0, PATH_POSES)[:, None] * (q[1] - q[0])
    path = {"ikine_path": ikine_path, "robot": robot, "Ts": robot.fkine(path_q), "q0": path_q[0]}
    ns = median_time("ikine_path(robot, Ts, q0)", path, budget, repeats) / PATH_POSES * 1e9
    print(f"  {f'ikine_path, N = {PATH_POSES} in order':<46}{ns:>10.0f}   each pose nearest the "
          "previous solution")

    poses = T[:NUMERIC_POSES]
    starts = q[:NUMERIC_POSES] + rng.normal(scale=NUMERIC_START_SPREAD, size=(NUMERIC_POSES, robot.n))
    print(f"numeric solvers, one solution from a start {NUMERIC_START_SPREAD} rad (normal) off, "
          f"mean over {NUMERIC_POSES} poses:")
    seconds, results = numeric_seconds(robot.ikine_lm, poses, starts)
    converged = [r for r in results if r.success]
    print(f"  {'kr16_models ikine_lm':<38}{seconds * 1e6:>10.1f} µs   converged "
          f"{len(converged)}/{NUMERIC_POSES}, {seconds / median_time('robot.ikine(T, q_ref)', single, budget, repeats):.0f}x the closed form")
    model = rtb_model(robot.model)
    if model is None:
        print("  roboticstoolbox-python ikine_LM: not installed")
        return
    fk_gap = np.abs(model.fkine(q[0]).A - T[0]).max()
    # Its tol bounds E = e^T e / 2: 1e-20 asks for |e| ~ 1e-10, the accuracy of ikine_lm.
    seconds, results = numeric_seconds(
        lambda pose, q0: model.ikine_LM(pose, q0=q0, tol=1e-20, joint_limits=True), poses, starts)
    converged = [(r, pose) for r, pose in zip(results, poses) if r.success]
    error = max((np.abs(robot.fkine(r.q) - pose).max() for r, pose in converged), default=np.nan)
    import roboticstoolbox
    print(f"  {f'roboticstoolbox {roboticstoolbox.__version__} ikine_LM':<38}{seconds * 1e6:>10.1f} µs   "
          f"converged {len(converged)}/{NUMERIC_POSES}, max |fkine(q) - T| = {error:.1e} "
          f"(its fkine vs ours: {fk_gap:.1e})")


def bench_simulate(robot, budget, repeats):
    """RK4 in C (sampled torques) against the same RK4 stepping in Python (a torque function)
    and against Pinocchio's aba in a Python RK4 loop: the study's fall from the zero pose."""
    steps = 1000
    t = np.linspace(0.0, 1.0, steps + 1)
    zero = np.zeros(robot.n)
    pm = build_pinocchio_model(robot.model)
    pd = pm.createData()

    def pinocchio_rk4():
        q, qd = zero.copy(), zero.copy()
        for k in range(steps):
            h = t[k + 1] - t[k]
            k1v = pin.aba(pm, pd, q, qd, zero)
            k2q, k2v = qd + h / 2 * k1v, pin.aba(pm, pd, q + h / 2 * qd, qd + h / 2 * k1v, zero)
            k3q, k3v = qd + h / 2 * k2v, pin.aba(pm, pd, q + h / 2 * k2q, qd + h / 2 * k2v, zero)
            k4q, k4v = qd + h * k3v, pin.aba(pm, pd, q + h * k3q, qd + h * k3v, zero)
            q = q + h / 6 * (qd + 2 * k2q + 2 * k3q + k4q)
            qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        return q

    namespace = {"simulate": simulate, "robot": robot, "t": t, "zero": zero,
                 "torque": lambda time, q, qd: zero, "pinocchio_rk4": pinocchio_rk4}
    rows = [("kr16_models, RK4 in C", "simulate(robot, zero, zero, t)"),
            ("kr16_models, RK4 in Python", "simulate(robot, zero, zero, t, torque)"),
            ("Pinocchio aba, RK4 in Python", "pinocchio_rk4()")]
    print(f"\n== simulate: {steps} RK4 steps (4 accelerations each), released from the zero pose ==")
    print("  (Pinocchio without friction, ours with it: the same arithmetic per step otherwise)")
    print(f"{'':<36}{'µs/step':>10}{'/ C':>10}")
    first = None
    for label, stmt in rows:
        seconds = median_time(stmt, namespace, budget, repeats) / steps
        first = first or seconds
        print(f"  {label:<34}{seconds * 1e6:>10.2f}{seconds / first:>10.1f}")


def pinocchio_loop(robot, batch, avx512=True):
    """Pinocchio's compiled loop (with AVX-512 instructions or without, ``avx512``) started on
    these states (:class:`pinocchio_cpp.PinocchioLoop`), after checking that it agrees with
    ``robot`` (the general kernels: Pinocchio takes every constant at run time) on the first
    of them."""
    names = {"fkine": "q", "jacob0": "q", "jacobe": "q", "inertia": "q", "coriolis": "q, qd",
             "gravload": "q", "rne": "q, qd, qdd", "accel": "q, qd, tau"}
    loop = PinocchioLoop(robot, batch["q"], batch["qd"], batch["qdd"], batch["tau"],
                         check=CHECK_STATES, avx512=avx512)
    count = len(batch["q"])
    for name, args in names.items():
        ours = getattr(robot, name)(*(batch[a.strip()][:CHECK_STATES] for a in args.split(",")))
        error = np.abs(ours - loop.results[name]).max()
        if not error <= LOOP_AGREEMENT * max(1.0, np.abs(ours).max()):
            loop.close()
            raise SystemExit(f"Pinocchio's C++ loop disagrees on {name}: max error {error:.1e}")
    print(f"Pinocchio C++ loop, N = {count}: agrees on every algorithm within "
          f"{LOOP_AGREEMENT:g} (relative to the largest entry) on {CHECK_STATES} states")
    return loop


def main(argv=None):
    """Parse the options, print the machine and versions, and benchmark each model."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter loops, 5 repeats")
    parser.add_argument("--models", default=",".join([case.name for case in CASES] +
                                                     ["lanes", "ikine", "simulate"]),
                        help="comma-separated subset of: %(default)s")
    parser.add_argument("--avx2", action="store_true",
                        help="on a CPU with AVX-512, run both sides as on one with AVX2 only: "
                             "our batches four states per vector, glibc and numpy without "
                             "AVX-512, Pinocchio's loop compiled with -mno-avx512f")
    arguments = sys.argv[1:] if argv is None else list(argv)
    options = parser.parse_args(arguments)
    selected = options.models.split(",")
    unknown = set(selected) - {case.name for case in CASES} - {"lanes", "ikine", "simulate"}
    if unknown:
        parser.error(f"unknown models: {', '.join(sorted(unknown))}")
    budget, repeats = (0.02, 5) if options.quick else (0.1, 7)
    if options.avx2:
        environment = avx2_environment()
        if any(os.environ.get(name) != value for name, value in environment.items()):
            # The kernels, glibc and numpy read these once, when they are loaded: start anew.
            sys.stdout.flush()
            os.execve(sys.executable, [sys.executable, str(Path(__file__).resolve()), *arguments],
                      {**os.environ, **environment})

    robot = KR16()
    zmm = None
    if options.avx2:
        lanes = robot._kernels.batch_lanes()
        zmm = zmm_instructions(loop_binary(avx512=False))
        if lanes != LANES or zmm:
            raise SystemExit(f"--avx2: the batches take {lanes} states per vector (not {LANES}) "
                             f"or Pinocchio's loop has {zmm} instructions on 512-bit registers; "
                             f"this CPU cannot stand in for one with AVX2 only")
    general = off_nominal()
    pm, S = aligned_model(robot)
    pmu = build_pinocchio_model(robot.model)
    assert pm.getFrameId(TOOL_FRAME) == pmu.getFrameId(TOOL_FRAME)
    namespace = {"robot": robot, "general": general, "model": robot.model, "pm": pm,
                 "pd": pm.createData(), "pmu": pmu, "pdu": pmu.createData(), "S": S,
                 "tool": pm.getFrameId(TOOL_FRAME), "LWA": pin.LOCAL_WORLD_ALIGNED,
                 "LOCAL": pin.LOCAL, "pin": pin, "pin_fkine": pin_fkine, "refk": refk,
                 "refd": refd, "np": np}
    rng = np.random.default_rng(20261214)
    batches = {count: states(robot, count, rng)
               for count in {CHECK_STATES, PINOCCHIO_LOOP, THREADED_BATCH, *BATCH_SIZES}}
    with contextlib.ExitStack() as stack:
        namespace["loops"] = {count: stack.enter_context(
                                  pinocchio_loop(general, batches[count], avx512=not options.avx2))
                              for count in BATCH_SIZES}
        print(f"machine: {platform.platform()}, {machine()}, {os.cpu_count()} CPUs, "
              f"load average {os.getloadavg()[0]:.2f} (other work skews the figures)")
        if options.avx2:
            print(f"run as a CPU with AVX2 and no AVX-512 (--avx2): "
                  f"{', '.join(f'{name}={value}' for name, value in avx2_environment().items())}; "
                  f"Pinocchio's loop compiled with -mno-avx512f, "
                  + ("not checked for 512-bit registers (no objdump)" if zmm is None
                     else "no instruction on a 512-bit register in it (objdump)"))
        print(f"versions: Python {platform.python_version()}, numpy {np.__version__}, "
              f"pinocchio {pin.__version__}, kr16_models {kr16_models.__version__}")
        print(f"robot: {robot!r}; timing: median of {repeats} loops of >= {budget * 1e3:g} ms "
              f"(time.perf_counter), after warm-up; timed in turn: the per-call statements of a "
              f"model, the batches of one N with Pinocchio's C++ loop, one and two threads, "
              f"the two sides of the lanes section")
        with ThreadPoolExecutor(max_workers=2) as pool:
            for case in CASES:
                if case.name in selected:
                    bench(case, robot, namespace, batches, pool, budget, repeats)
        if "lanes" in selected:
            bench_lanes(budget, repeats)
        if "ikine" in selected:
            bench_ikine(robot, rng, budget, repeats)
        if "simulate" in selected:
            bench_simulate(robot, budget, repeats)


if __name__ == "__main__":
    main()
