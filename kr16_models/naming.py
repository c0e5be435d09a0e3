"""What a robot may be called, and which strings of a description may hold what.

A robot's name becomes file names (``generated/<robot>/<robot>.h``, ``_<robot>.pyx``,
``_<robot>_kernels.pxd``, staging folders, the compiled module ``kr16_models._<robot>`` and its
shared library), C identifiers (``<robot>_<kernel>_batch``) and a Python module name, so it is
held to an identifier, to a length every one of those takes, and away from the names the
runtime already uses. The other strings of a description (title, joint names, sources, the
file's own name) are data: the emitters write them only as escaped literals, and the rules
here keep them free of the characters that a single-line field has no business holding.

This module is plain Python (no NumPy, no SymPy): the generator, the runtime and the build all
use it.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path

#: A robot name: a lowercase identifier.
ROBOT_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

#: Longest robot name. The longest things a name ends up in are the compiled module's file name
#: (``_<robot>`` + a platform tag of about 40 characters, + a cache key where a user arm is
#: built into the cache) and the C identifiers (``<robot>_jacob_analytic_nominal_batch``,
#: name + 29); 64 keeps all of them far below the 255 bytes a file name may take and the 63
#: significant characters C99 guarantees for an internal identifier are only exceeded by the
#: fixed suffix, which every compiler the project builds with distinguishes.
MAX_NAME_LENGTH = 64
#: Longest joint name and title (they appear in tables of the document and in messages).
MAX_LABEL_LENGTH = 500

#: Header names a robot may not take: ``generated/<robot>/`` is on the include path of the
#: robot's build, so ``<robot>.h`` would shadow a system header of that name (the C standard
#: headers, the POSIX and glibc ones that Python.h and numpy include, and the kernels' own).
#: Python.h is listed in lower case because some file systems ignore case.
RESERVED_HEADERS = frozenset("""
    assert complex ctype errno fenv float inttypes iso646 limits locale math setjmp signal
    stdalign stdarg stdatomic stdbool stddef stdint stdio stdlib stdnoreturn string tgmath
    threads time uchar wchar wctype
    alloca dirent dlfcn endian fcntl features grp langinfo libintl malloc memory netdb poll
    pthread pwd sched semaphore strings syslog termios unistd utime
    python pyconfig pyport kernel_math
""".split())

#: Suffix of the Cython declaration file of a robot's kernels (``_<robot>_kernels.pxd``): a
#: robot named ``<other>_kernels`` would own the file name of ``<other>``'s declarations.
KERNELS_SUFFIX = "_kernels"

_PACKAGE = Path(__file__).resolve().parent
_SOURCE_SUFFIXES = (".py", ".pyx", ".pxd")


def runtime_modules() -> frozenset:
    """Names of the modules and subpackages the runtime package ships, robots excluded.

    They are the package's own sources (``.py``, ``.pyx``, ``.pxd`` files, and folders with an
    ``__init__.py``); a robot's compiled module has its sources in ``generated/<robot>/``, never
    in the package, so this is derived from what is shipped rather than listed by hand.
    """
    names = set()
    for path in _PACKAGE.iterdir():
        if path.is_file() and path.suffix in _SOURCE_SUFFIXES:
            names.add(path.name.split(".")[0])
        elif path.is_dir() and (path / "__init__.py").is_file():
            names.add(path.name)
    return frozenset(names)


#: What a single-state C kernel returns: nothing, or an ``int`` status (0: the state has a
#: result; nonzero: it has none, as M(q) singular for ``accel``).
RETURN_TYPES = ("void", "int")


def _checked_kernel(kernel) -> str:
    """A kernel's name as a capsule names it: an identifier, else TypeError."""
    if not isinstance(kernel, str) or not kernel.isidentifier():
        raise TypeError(f"kernel: expected a kernel's name (an identifier), got {kernel!r:.80}")
    return kernel


def _checked_arguments(arguments, label: str, per_state: bool = False):
    """``arguments`` if it is a list of ``(name, number of doubles)`` pairs (an identifier and
    an int >= 1), or with ``per_state`` of ``(name, number of doubles, per state)`` triples,
    else TypeError naming ``label``."""
    width, what = ((3, "(name, number of doubles, per state) triples") if per_state
                   else (2, "(name, number of doubles) pairs"))
    if not isinstance(arguments, (list, tuple)) or not all(
            isinstance(item, (list, tuple)) and len(item) == width
            and isinstance(item[0], str) and item[0].isidentifier()
            and isinstance(item[1], int) and not isinstance(item[1], bool) and item[1] >= 1
            and (not per_state or isinstance(item[2], bool)) for item in arguments):
        raise TypeError(f"{label}: expected a list of {what}, got {arguments!r:.80}")
    return arguments


def capsule_name(kernel: str, inputs, outputs, returns: str = "void") -> str:
    """The name of the capsule that holds a kernel's C function: the kernel's name and its
    signature, ``kr16_models.kernel.fkine(q[6],...)->(T[16])`` (``inputs`` and ``outputs``:
    ``(name, number of doubles)`` in the order of the C arguments), followed by ``:int`` for a
    function that returns an ``int`` status (``returns``, one of :data:`RETURN_TYPES`):
    ``kr16_models.kernel.accel(q[6],qd[6],...)->(qdd[6]):int``. Compiled code that calls a
    kernel through its capsule asks for the name of the signature it will call with
    (PyCapsule_IsValid), so a capsule of another kernel, robot size, parameter count or return
    type is refused instead of called."""
    _checked_kernel(kernel)
    if not isinstance(returns, str) or returns not in RETURN_TYPES:
        raise ValueError(f"returns: expected one of {RETURN_TYPES}, got {returns!r:.80}")

    def listed(arguments, label):
        return ",".join(f"{name}[{size}]" for name, size in _checked_arguments(arguments, label))

    return (f"kr16_models.kernel.{kernel}({listed(inputs, 'inputs')})"
            f"->({listed(outputs, 'outputs')})" + ("" if returns == "void" else f":{returns}"))


def batch_capsule_name(kernel: str, inputs, outputs) -> str:
    """The name of the capsule that holds a kernel's batch C function, ``void
    <robot>_<kernel>_batch(size_t count, inputs..., outputs...)``: its signature with the
    per-state arguments sized ``[count,<doubles per state>]``, ``kr16_models.batch.ikine(count,
    T[count,16],q_ref[count,6],base[16],tool[16])->(solutions[count,48],valid[count,8],
    status[count,8])``. ``inputs``: ``(name, number of doubles, per state)`` in the order of
    the C arguments; ``outputs``: ``(name, number of doubles per state)``. As for
    :func:`capsule_name`, compiled code asks for the name of the signature it will call with."""
    _checked_kernel(kernel)
    listed = ",".join(f"{name}[count,{size}]" if per_state else f"{name}[{size}]"
                      for name, size, per_state in _checked_arguments(inputs, "inputs", True))
    written = ",".join(f"{name}[count,{size}]"
                       for name, size in _checked_arguments(outputs, "outputs"))
    return f"kr16_models.batch.{kernel}(count,{listed})->({written})"


def module_name(robot: str) -> str:
    """The compiled module of a shipped robot, inside the package: ``_<robot>``."""
    if not isinstance(robot, str):
        raise TypeError(f"robot: expected a robot's name (str), got {type(robot).__name__}")
    if not ROBOT_NAME.match(robot):
        raise ValueError(f"robot: expected a robot's name (a lowercase identifier), got "
                         f"{robot!r:.80}")
    return f"_{robot}"


def robot_name_problem(name) -> str | None:
    """Why ``name`` cannot name a robot, or None when it can."""
    if not isinstance(name, str):
        return "must be a string"
    if len(name) > MAX_NAME_LENGTH:
        return f"must be at most {MAX_NAME_LENGTH} characters (it names files and C functions)"
    if not ROBOT_NAME.match(name):
        return "must be a lowercase identifier (a letter, then letters, digits, _)"
    if module_name(name) in runtime_modules():
        return (f"is taken: the runtime has a module named {module_name(name)!r} "
                f"(kr16_models.{module_name(name)})")
    if name in RESERVED_HEADERS:
        return f"is taken: {name}.h would shadow the C header of that name"
    if name.endswith(KERNELS_SUFFIX):
        return (f"must not end in {KERNELS_SUFFIX!r} (the declarations of robot "
                f"{name[:-len(KERNELS_SUFFIX)]!r} use that file name)")
    return None


def _unprintable(char: str) -> bool:
    """Control and format characters, and the line and paragraph separators: what a
    single-line field cannot hold without changing how it reads (or where a line ends)."""
    return unicodedata.category(char) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp")


def label_problem(text, multiline: bool = False, limit: int | None = MAX_LABEL_LENGTH) -> str | None:
    """Why ``text`` cannot be a title, joint name or source text, or None when it can.

    ``multiline`` texts (the ``[sources]`` entries) may hold newlines and tabs; no text may hold
    other control or format characters (a right-to-left override, a zero-width joiner, an
    escape sequence), which would make the text read differently from what it holds.
    """
    if not isinstance(text, str):
        return "must be a string"
    if limit is not None and len(text) > limit:
        return f"must be at most {limit} characters"
    allowed = "\n\t" if multiline else ""
    for char in text:
        if char not in allowed and _unprintable(char):
            return (f"must not hold the control or format character U+{ord(char):04X} "
                    f"({unicodedata.name(char, 'unnamed')})")
    if not multiline and not text.strip():
        return "must not be empty"
    return None
