"""libmvec's four-lane atan2 timed alone, for the lanes section of benchmarks/bench.py.

The inverse-kinematics kernel gathers its atan2 into calls of four values (kernel_math.h): the
one-state kernel calls ``_ZGVdN4vv_atan2`` on four of one state's values, the four-state kernel
on one value of four states. Both make about the same number of calls per state, so that part
of the kernel's time is the same on both sides of the lanes comparison, and bounds its
speed-up. This module measures it.

* :func:`atan2_binary`: ``atan2_calls.c`` compiled with ``-O2`` (AVX2 by its function
  attribute), linked with libmvec, cached in ``build/bench/`` (:func:`compiled.cached_binary`).
* :func:`atan2_call_seconds`: best seconds per call of the binary's loop of independent calls.
* :func:`atan2_calls_per_state`: the calls per state of a generated kernel, one state at a time
  and four states per vector, read from its C source.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

from compiled import cached_binary

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "atan2_calls.c"
#: The comment the C emitter writes above each group of gathered atan2 of a one-state kernel.
_GROUP = re.compile(r"/\* (\d+) atan2, (\d+) per call \(kernel_math\.h\)\. \*/")


def atan2_binary() -> Path:
    """The compiled loop (built once per source and command, into build/bench/)."""
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise RuntimeError("the atan2 loop needs a C compiler (gcc)")
    command = [compiler, "-O2", "-std=c11", "-D_POSIX_C_SOURCE=200112L", str(SOURCE),
               "-lmvec", "-lm"]
    return cached_binary("atan2_calls", SOURCE, command)


def atan2_call_seconds(calls: int = 2500, repeats: int = 20) -> float:
    """Best seconds per four-lane atan2 call over ``repeats`` passes of ``calls`` calls: an
    in-cache figure (2500 calls' arguments and results, 240 KB, fit a core's L2 cache)."""
    result = subprocess.run([str(atan2_binary()), str(calls), str(repeats)],
                            capture_output=True, text=True, check=True)
    return float(result.stdout.split()[0])


def atan2_calls_per_state(source: Path, lanes: int = 4) -> tuple:
    """``(one state at a time, four states per vector)``: the atan2 calls per state of the
    kernel whose C source is ``source``. One state at a time, each group of ``k`` gathered
    values takes ``ceil(k / lanes)`` calls; four states per vector, each value one call for
    ``lanes`` states. ``(0, 0)`` for a kernel without atan2."""
    text = source.read_text(encoding="utf-8")
    groups = [(int(count), int(per_call)) for count, per_call in _GROUP.findall(text)]
    if not groups and "kernel_atan2_4(" in text:
        raise ValueError(f"{source}: atan2 calls without the emitter's group comment")
    if any(per_call != lanes for _, per_call in groups):
        raise ValueError(f"{source}: atan2 gathered other than {lanes} per call")
    one = sum(-(-count // lanes) for count, _ in groups)
    return one, sum(count for count, _ in groups) / lanes
