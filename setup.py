"""Build the compiled kernels from the sources committed in generated/ (SymPy is not needed).

One extension per robot folder in generated/ (``kr16_models._<robot>``), listed by the folder's
manifest.json, plus the hand-written input checks they share (``kr16_models._checks``).
"""

import importlib.util
import json
import os
import platform
import shutil
import sys
import sysconfig
from pathlib import Path

import numpy
from Cython.Build import cythonize
from setuptools import Extension, setup

ROOT = Path(__file__).resolve().parent
GENERATED = "generated"


def _load_layout():
    """kr16_models/layout.py by its path (plain Python: the package itself is not built yet)."""
    spec = importlib.util.spec_from_file_location("kr16_models_layout", ROOT / "kr16_models" / "layout.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


layout = _load_layout()
# -O3 lets the compiler vectorise the batch loops; no -ffast-math: NaN/inf and IEEE rounding
# must behave as in the numpy reference. -fno-math-errno only stops sqrt and the like from
# setting errno (nothing reads it), so sqrt becomes one instruction; results are unchanged.
COMPILE_ARGS = ["-O3", "-std=c99", "-fno-math-errno"] if os.name != "nt" else ["/O2"]


def libmvec_available() -> bool:
    """Whether glibc's vector math library has the sin, cos and atan2 that the kernels'
    kernel_math.h calls on AVX2 CPUs (x86-64, glibc >= 2.35); elsewhere it calls the scalar
    functions."""
    if platform.system() != "Linux" or platform.machine() != "x86_64":
        return False
    libc, version = platform.libc_ver()
    try:
        major, minor = (int(part) for part in version.split(".")[:2])
    except ValueError:
        return False
    return libc == "glibc" and (major, minor) >= (2, 35)


# Where libmvec is linked, KERNEL_MATH_LIBMVEC lets kernel_math.h call it.
MATH = ({"define_macros": [("KERNEL_MATH_LIBMVEC", "1")], "libraries": ["mvec", "m"]}
        if libmvec_available() else {})


def build_problem() -> str | None:
    """What this machine lacks to compile the extensions (a C compiler, Python's headers), or
    None: said before the build starts, so that the message is not lost in pip's output."""
    # The compiler setuptools will call: $CC, else the one Python was built with.
    compiler = (os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc").split()[0]
    if os.name != "nt" and shutil.which(compiler) is None:
        return (f"no C compiler: `{compiler}` was not found; install one "
                "(Debian/Ubuntu: apt-get install build-essential) or set CC")
    header = Path(sysconfig.get_paths()["include"]) / "Python.h"
    if not header.is_file():
        version = sysconfig.get_python_version()
        return (f"no Python headers: {header} is missing; install them "
                f"(Debian/Ubuntu: apt-get install python{version}-dev)")
    return None


def robot_extensions():
    extensions = []
    try:
        folders = layout.robot_folders(ROOT / GENERATED)
    except layout.LayoutError as error:
        raise SystemExit(f"kr16-models: {error}") from None
    for robot, path in folders.items():
        manifest = json.loads((path / "manifest.json").read_text())
        folder = path.relative_to(ROOT).as_posix()
        extensions.append(Extension(
            f"kr16_models._{robot}",
            sources=[f"{folder}/{manifest['extension']}"] + [f"{folder}/{s}" for s in manifest["sources"]],
            include_dirs=[folder, numpy.get_include()],
            extra_compile_args=COMPILE_ARGS,
            **MATH,
        ))
    if not extensions:
        raise SystemExit(f"no generated robot found in {ROOT / GENERATED}: run `kr16-models generate`")
    return extensions


problem = build_problem()
if problem:
    print(f"kr16-models: cannot build the compiled kernels: {problem}", file=sys.stderr)
    raise SystemExit(f"kr16-models: {problem}")

extensions = [Extension(f"kr16_models.{name}", [f"kr16_models/{name}.pyx"],
                        include_dirs=[numpy.get_include()], extra_compile_args=COMPILE_ARGS)
              for name in ("_checks", "_integrate", "ikine_select")] + robot_extensions()

setup(
    ext_modules=cythonize(
        extensions,
        include_path=[".", *sorted(str(p) for p in layout.robot_folders(ROOT / GENERATED).values())],
        build_dir="build/cython",
        compiler_directives={"language_level": 3},
    ),
)
