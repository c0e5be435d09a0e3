"""Build the compiled kernels from the sources committed in generated/ (SymPy is not needed).

One extension per robot folder in generated/ (``kr16_models._<robot>``), as
``kr16_models.layout.robot_folders`` lists them, plus the hand-written modules they share
(``kr16_models._checks`` and the others of ``kr16_models.build.PACKAGE_MODULES``). The flags and
the build steps live in kr16_models/build.py, which the per-user cache of a user's own arms uses
too; it and layout.py are loaded here by path, since the package is not importable before it
is built.

``KR16_MODELS_ROBOTS=kr16,puma560`` (comma-separated) builds only those robots: a faster
development build; a wheel holds every robot of generated/.
"""

import importlib.util
import os
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
GENERATED = ROOT / "generated"


def _load(name):
    """kr16_models/<name>.py by its path (plain Python: the package itself is not built yet)."""
    spec = importlib.util.spec_from_file_location(f"kr16_models_{name}", ROOT / "kr16_models" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


build, layout = _load("build"), _load("layout")


def robot_folders() -> dict:
    """``{robot: folder}`` to build: every robot of generated/, or those KR16_MODELS_ROBOTS names."""
    try:
        folders = layout.robot_folders(GENERATED)
    except layout.LayoutError as error:
        raise SystemExit(f"kr16-models: {error}") from None
    chosen = [name.strip() for name in os.environ.get("KR16_MODELS_ROBOTS", "").split(",") if name.strip()]
    if chosen:
        unknown = sorted(set(chosen) - set(folders))
        if unknown:
            raise SystemExit(f"KR16_MODELS_ROBOTS: no generated robot named {', '.join(unknown)} in {GENERATED}")
        folders = {robot: folder for robot, folder in folders.items() if robot in chosen}
    if not folders:
        raise SystemExit(f"kr16-models: no generated robot found in {GENERATED} (a source tree holds "
                         "generated/<robot>/manifest.json for every shipped robot)")
    return folders


def extensions() -> list:
    robots = [build.robot_extension(folder.relative_to(ROOT), f"kr16_models._{robot}", root=ROOT)
              for robot, folder in robot_folders().items()]
    return build.package_extensions(ROOT) + robots


class CythonizeThenBuild(build_ext):
    """Translate the .pyx files to C when building, not when setup.py is read, so that making
    an sdist needs neither a Cython run nor a compiler; extensions are compiled side by side."""

    def finalize_options(self):
        super().finalize_options()
        if self.parallel is None:
            self.parallel = os.cpu_count() or 1

    def run(self):
        include_path = [ROOT, *robot_folders().values()]
        translated = {extension.name: extension
                      for extension in build.cythonize_all(self.extensions, include_path, Path("build", "cython"))}
        # The extensions were finalised by build_ext already: keep them, with the C sources.
        for extension in self.extensions:
            extension.sources = translated[extension.name].sources
        super().run()


# What this machine lacks to compile (a C compiler, Python's headers) is said before the build
# starts, so that the message is not lost in pip's output; an sdist needs neither.
if {"build", "build_ext", "bdist_wheel", "install", "develop", "editable_wheel"} & set(sys.argv[1:]):
    try:
        build.check_toolchain()
    except build.BuildError as error:
        print(f"kr16-models: cannot build the compiled kernels: {error}", file=sys.stderr)
        raise SystemExit(f"kr16-models: {error}") from None

setup(ext_modules=extensions(), cmdclass={"build_ext": CythonizeThenBuild})
