"""Compile a generated robot folder into an extension module: the one build logic of the project.

``setup.py`` builds the shipped robots with it (it loads this file by path, before the package
is installed), and :mod:`kr16_models.cache` builds a user's arm with it into the per-user
cache, so a wheel and the cache compile with the same flags.

This module needs only the standard library at import; setuptools, Cython and numpy are
imported by the functions that build, and a missing one raises :class:`BuildError` naming what
to install.
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import sysconfig
from functools import lru_cache
from pathlib import Path

#: The optional dependencies that generating and compiling a model needs.
EXTRA = "generate"
INSTALL_EXTRA = f"pip install 'kr16-models[{EXTRA}]'"

# -O3 lets the compiler vectorise the batch loops; no -ffast-math: NaN/inf and IEEE rounding
# must behave as in the numpy reference. -fno-math-errno only stops sqrt and the like from
# setting errno (nothing reads it), so sqrt becomes one instruction; results are unchanged.
# -g0 after Python's own CFLAGS (which carry -g) and a stripped link keep debug information
# out of the modules: it is most of their size and no user of the wheel reads it.
if os.name == "nt":
    COMPILE_ARGS, LINK_ARGS = ["/O2"], []
else:
    COMPILE_ARGS = ["-O3", "-std=c99", "-fno-math-errno", "-g0"]
    LINK_ARGS = ["-Wl,-S"] if platform.system() == "Darwin" else ["-s"]

#: The compiled modules of the package itself (hand-written Cython, shared by every robot).
PACKAGE_MODULES = ("_checks", "_integrate", "ikine_select")


class BuildError(RuntimeError):
    """A model cannot be generated or compiled here: says what is missing and how to install it."""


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


def math_options() -> dict:
    """Extension options of the kernels' math: where libmvec is linked, KERNEL_MATH_LIBMVEC
    lets kernel_math.h call it."""
    if libmvec_available():
        return {"define_macros": [("KERNEL_MATH_LIBMVEC", "1")], "libraries": ["mvec", "m"]}
    return {}


def _setuptools():
    try:
        import numpy
        import setuptools
        from Cython.Build import cythonize
    except ImportError as error:
        raise BuildError(f"compiling a model needs {error.name}, part of the '{EXTRA}' extra: "
                         f"{INSTALL_EXTRA}") from None
    return setuptools, cythonize, numpy


def _path(value, name) -> Path:
    # This module is loaded by path from setup.py: its checks need nothing of the package.
    if isinstance(value, (bytes, bytearray)) or not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{name}: expected a path (str or os.PathLike), got "
                        f"{type(value).__name__}")
    return Path(value)


def _paths(value, name) -> list:
    if isinstance(value, (str, bytes, os.PathLike)) or not isinstance(value, (list, tuple)):
        raise TypeError(f"{name}: expected a list of paths, got {type(value).__name__}")
    return [_path(item, name) for item in value]


def _flag(value, name) -> bool:
    if not isinstance(value, bool):
        raise TypeError(f"{name}: expected True or False, got {type(value).__name__}")
    return value


def _extension(value, name):
    setuptools, _, _ = _setuptools()
    if not isinstance(value, setuptools.Extension):
        raise TypeError(f"{name}: expected a setuptools Extension (package_extensions, "
                        f"robot_extension), got {type(value).__name__}")
    return value


def package_extensions(root: Path) -> list:
    """The package's own compiled modules, sources under ``root/kr16_models``."""
    root = _path(root, "root")
    missing = [name for name in PACKAGE_MODULES
               if not (root / "kr16_models" / f"{name}.pyx").is_file()]
    if missing:
        raise ValueError(f"root: {root} is not a source tree of kr16-models (no "
                         f"kr16_models/{missing[0]}.pyx)")
    setuptools, _, numpy = _setuptools()
    return [setuptools.Extension(f"kr16_models.{name}", [f"kr16_models/{name}.pyx"],
                                 include_dirs=[numpy.get_include()],
                                 extra_compile_args=COMPILE_ARGS, extra_link_args=LINK_ARGS)
            for name in PACKAGE_MODULES]


def read_manifest(folder: Path) -> dict:
    """The manifest.json of a generated robot folder; ValueError naming the folder if absent."""
    path = _path(folder, "folder") / "manifest.json"
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except OSError:
        raise ValueError(f"{folder}: not a generated robot folder (no manifest.json); "
                         "write one with `kr16-models generate FILE --output DIR`") from None
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON: {error}") from None
    robot = manifest.get("robot")
    if not isinstance(robot, str) or not robot.isidentifier() or not robot.islower():
        raise ValueError(f"{path}: robot: expected a lowercase identifier, got {robot!r}")
    return manifest


def robot_extension(folder, module_name: str, extension_source=None, root=None):
    """The Extension of one generated robot folder (``generated/<robot>/``), named
    ``module_name``; ``extension_source`` replaces the folder's ``_<robot>.pyx`` (the cache
    compiles a copy named after the module). A relative ``folder`` is taken from ``root``
    (default: the current folder) and stays relative in the sources, as an sdist needs."""
    folder = _path(folder, "folder")
    if not isinstance(module_name, str) or not all(part.isidentifier()
                                                   for part in module_name.split(".")):
        raise TypeError(f"module_name: expected a dotted module name, got {module_name!r:.80}")
    setuptools, _, numpy = _setuptools()
    manifest = read_manifest(Path(root or ".") / folder)
    sources = [str(extension_source or folder / manifest["extension"])]
    sources += [str(folder / source) for source in manifest["sources"]]
    return setuptools.Extension(module_name, sources=sources,
                                include_dirs=[str(folder), numpy.get_include()],
                                extra_compile_args=COMPILE_ARGS, extra_link_args=LINK_ARGS,
                                **math_options())


def cythonize_all(extensions, include_path, build_dir, quiet=False) -> list:
    """The extensions with their .pyx sources translated to C (``build_dir`` holds the C)."""
    if not isinstance(extensions, (list, tuple)):
        raise TypeError(f"extensions: expected a list of setuptools Extensions, got "
                        f"{type(extensions).__name__}")
    extensions = [_extension(extension, "extensions") for extension in extensions]
    include_path = _paths(include_path, "include_path")
    build_dir = _path(build_dir, "build_dir")
    quiet = _flag(quiet, "quiet")
    _, cythonize, _ = _setuptools()
    return cythonize(extensions, include_path=[str(p) for p in include_path],
                     build_dir=str(build_dir), quiet=quiet,
                     compiler_directives={"language_level": 3})


def compiler_command() -> list:
    """The C compiler setuptools will call (``CC`` if set, else Python's own), as argv."""
    return shlex.split(os.environ.get("CC") or sysconfig.get_config_var("CC") or "cc")


@lru_cache(maxsize=None)
def _compiler_version(executable: str) -> str:
    try:
        result = subprocess.run([executable, "--version"], capture_output=True, text=True,
                                timeout=30)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    lines = (result.stdout or result.stderr).strip().splitlines()
    return lines[0] if lines else "unknown"


def check_toolchain(python_include=None) -> None:
    """Raise :class:`BuildError`, naming what to install, unless a C compiler, the Python
    headers, setuptools and Cython are all here (``python_include``: where Python.h should be,
    the running interpreter's include folder by default). Imports nothing: loading a model
    already built asks this too."""
    for module in ("setuptools", "Cython", "numpy"):
        if importlib.util.find_spec(module) is None:
            raise BuildError(f"compiling a model needs {module}, part of the '{EXTRA}' extra: "
                             f"{INSTALL_EXTRA}")
    if os.name == "nt":
        return  # setuptools finds MSVC itself and says so if it is missing
    command = compiler_command()
    if not command or shutil.which(command[0]) is None:
        shown = command[0] if command else ""
        raise BuildError(f"no C compiler: `{shown}` was not found; install one "
                         "(Debian/Ubuntu: apt-get install build-essential) or set CC")
    include = sysconfig.get_paths()["include"] if python_include is None else python_include
    header = _path(include, "python_include") / "Python.h"
    if not header.is_file():
        version = sysconfig.get_python_version()
        raise BuildError(f"no Python headers: {header} is missing; install them "
                         f"(Debian/Ubuntu: apt-get install python{version}-dev)")


def toolchain() -> dict:
    """Everything about the compiler and its flags that changes a compiled module (part of the
    cache key)."""
    command = compiler_command()
    executable = shutil.which(command[0]) if command else None
    return {
        "compiler": command,
        "compiler_version": _compiler_version(executable) if executable else "absent",
        "compile_args": COMPILE_ARGS,
        "link_args": LINK_ARGS,
        "math": math_options(),
        "python_cflags": sysconfig.get_config_var("CFLAGS"),
        "environment": {name: os.environ.get(name) for name in ("CFLAGS", "CPPFLAGS", "LDFLAGS")
                        if os.environ.get(name)},
    }


def compile_extension(extension, output_dir: Path, work_dir: Path, include_path,
                      quiet: bool = True) -> Path:
    """Translate and compile one Extension; return the path of the module written into
    ``output_dir`` (``work_dir`` holds the intermediate C and objects)."""
    setuptools, _, _ = _setuptools()
    import setuptools.errors
    from setuptools.command.build_ext import build_ext

    extension = _extension(extension, "extension")
    output_dir, work_dir = _path(output_dir, "output_dir"), _path(work_dir, "work_dir")
    include_path = _paths(include_path, "include_path")
    quiet = _flag(quiet, "quiet")
    check_toolchain()
    extensions = cythonize_all([extension], include_path, work_dir / "cython", quiet=quiet)
    distribution = setuptools.Distribution({"name": extension.name, "ext_modules": extensions})
    distribution.verbose = not quiet
    command = build_ext(distribution)
    command.build_lib = str(output_dir)
    command.build_temp = str(work_dir / "objects")
    command.parallel = os.cpu_count() or 1
    command.ensure_finalized()
    try:
        command.run()
    except (setuptools.errors.CompileError, setuptools.errors.LinkError,
            setuptools.errors.ExecError, setuptools.errors.PlatformError) as error:
        raise BuildError(f"compiling {extension.name} failed ({error}); the compiler's "
                         "messages are above") from None
    return Path(output_dir) / (extension.name.replace(".", os.sep)
                               + sysconfig.get_config_var("EXT_SUFFIX"))
