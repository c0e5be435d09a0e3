"""A user's own arm: generated and compiled on first use into a per-user cache, then imported.

:meth:`kr16_models.Robot.from_description` (and ``kr16-models build``) goes from a description
to a compiled module with the same generator and the same build logic
(:mod:`kr16_models.build`) as the shipped robots, but writes the result into a cache instead of
the package, so an installed wheel needs no source tree and no rebuild of its own robots.

Where the cache is
    ``$KR16_MODELS_CACHE`` if set; else ``$XDG_CACHE_HOME/kr16-models`` or
    ``~/.cache/kr16-models`` (Linux and other Unix), ``~/Library/Caches/kr16-models`` (macOS),
    ``%LOCALAPPDATA%\\kr16-models\\Cache`` (Windows). Deleting it is always safe: what is
    missing is built again.

What an entry is
    One folder per compiled module, ``<cache>/_<robot>_<key>_<toolchain>/``: the module
    (``_<robot>_<key>_<toolchain>.<abi>.so``), the description it came from (``source/``), the
    generated sources (``generated/<robot>/``, as ``kr16-models generate`` writes them) and
    ``entry.json``, everything the key was made from. ``<key>`` is a digest of what the model
    is and what can import it: the description's text (and the import options of a URDF),
    the generator's own source, the numpy version, the Python ABI and the package's compiled
    interface (``_checks.pxd``); ``<toolchain>`` a digest of what made the binary: the SymPy
    and Cython versions, the C compiler, its version and its flags. The module is named like
    its folder, so two versions of one arm live side by side in one process, and an arm named
    like a shipped robot (``kr16``) never shadows ``kr16_models._kr16``.

Without the tools
    Loading needs only the wheel: where SymPy, Cython or a C compiler is missing, the newest
    entry with the same ``<key>`` is imported whatever toolchain made it; only a model never
    built needs the ``generate`` extra (SymPy, Cython, setuptools) and a C compiler.

Building concurrently
    A build happens in a staging folder of its own (``<cache>/.staging/<module>.<host>.<pid>.*``)
    and is published by one rename, so an interrupted build leaves no entry, only its staging
    folder, which a later build removes once its process is gone. Builds of one module take a
    file lock in turn, so a second process waits for the first and imports its result; where
    the rename finds an entry (another process published first), the build's own staging
    folder is removed and the published entry is used: nobody deletes anyone else's work.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import json
import os
import re
import shutil
import socket
import sys
import sysconfig
import time
import tomllib
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from . import build as _build
from . import validation
from .build import EXTRA, INSTALL_EXTRA, BuildError

#: The import name of the generator package: the one place the runtime names it.
GENERATOR_PACKAGE = "kr16_models.generator"
#: Overrides the cache folder.
CACHE_VARIABLE = "KR16_MODELS_CACHE"
#: The modules the generator needs beyond the runtime (the ``generate`` extra).
GENERATOR_MODULES = ("sympy",)
#: The description formats :func:`load_description` reads, by file suffix.
FORMATS = {".toml": "toml", ".urdf": "urdf"}

_PACKAGE = Path(__file__).resolve().parent
_DIGEST_LENGTH = 16  # hex digits of each digest in a module name (64 bits)
_ENTRY = "entry.json"
_NAME = re.compile(r"[a-z][a-z0-9_]*")  # as the generator's loader requires


def cache_dir() -> Path:
    """The per-user cache folder (see the module's documentation); not created here."""
    override = os.environ.get(CACHE_VARIABLE)
    if override:
        return Path(override).expanduser()
    if sys.platform == "win32":
        base = os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local"
        return Path(base) / "kr16-models" / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "kr16-models"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "kr16-models"


def generator(module: str):
    """Import ``<generator package>.<module>``; :class:`BuildError` naming the ``generate``
    extra where SymPy is missing."""
    if not validation.text(module, "module").isidentifier():
        raise ValueError(f"module: expected a module of the generator, got {module!r:.80}")
    try:
        return importlib.import_module(f"{GENERATOR_PACKAGE}.{module}")
    except ModuleNotFoundError as error:
        if error.name in GENERATOR_MODULES:
            raise BuildError(f"generating a model needs {error.name}, part of the '{EXTRA}' "
                             f"extra: {INSTALL_EXTRA}") from None
        raise


def _generator_folder() -> Path:
    spec = importlib.util.find_spec(GENERATOR_PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        raise BuildError(f"the generator package {GENERATOR_PACKAGE!r} is not installed: "
                         "reinstall kr16-models")
    return Path(next(iter(spec.submodule_search_locations)))


def _hash_files(paths, root: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


@lru_cache(maxsize=None)
def generator_source_sha256() -> str:
    """sha256 over the generator's Python sources and templates (not the shipped
    descriptions, which a user's arm does not use)."""
    folder = _generator_folder()
    files = [p for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts
             and (p.suffix == ".py" or p.parent.name == "templates")]
    return _hash_files(files, folder)


@lru_cache(maxsize=None)
def _package_interface_sha256() -> str:
    """sha256 of what a compiled robot module is built against inside this package."""
    return _hash_files([_PACKAGE / "_checks.pxd", _PACKAGE / "build.py"], _PACKAGE)


def _digest(inputs: dict) -> str:
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:_DIGEST_LENGTH]


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def _import_target() -> dict:
    """What a compiled module must match to be imported here."""
    import numpy

    from . import __version__

    return {
        "python": {"cache_tag": sys.implementation.cache_tag,
                   "extension_suffix": sysconfig.get_config_var("EXT_SUFFIX"),
                   "platform": sysconfig.get_platform()},
        "numpy": numpy.__version__,
        "kr16_models": {"version": __version__, "interface_sha256": _package_interface_sha256()},
    }


# Sources ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Description:
    """A description as text, with everything that makes the compiled model (what a robot
    carries through pickling, so that another process or machine can build the same model).

    Attributes
    ----------
    format : str
        ``"toml"`` or ``"urdf"``.
    text : str
        The file's content as written.
    options : tuple
        Sorted ``(name, value)`` pairs: the import options of a URDF.
    toml : str
        The description in TOML (``text`` itself for a TOML file).
    robot : str
        The description's ``name``: the robot's name.
    """

    format: str
    text: str
    options: tuple = ()
    toml: str = field(default="", repr=False)
    robot: str = ""

    def key_inputs(self) -> dict:
        return {"format": self.format, "sha256": hashlib.sha256(self.text.encode()).hexdigest(),
                "options": [list(pair) for pair in self.options],
                "generator_sha256": generator_source_sha256()}

    def toolchain_inputs(self) -> dict:
        return {"sympy": _version("sympy"), "cython": _version("Cython"), **_build.toolchain()}


def description_from_urdf(urdf_text: str, options: dict) -> str:
    """The description (TOML text) of a URDF with its import options.

    This is the URDF importer of ``kr16-models import-urdf``
    (``<generator>.urdf.import_text(urdf_text, **options)``). The key of a URDF's entry is the
    URDF's own text and these options, so a change of either rebuilds.
    """
    validation.text(urdf_text, "urdf_text")
    validation.instance(options, "options", dict, "a dict of import options")
    try:
        importer = generator("urdf")
    except ModuleNotFoundError:
        raise ValueError("path: URDF files are not supported by this version of kr16-models; "
                         "write the arm as a TOML description (docs/description-format.md)"
                         ) from None
    return importer.import_text(urdf_text, **options)


def _robot_name(toml_text: str, where) -> str:
    """The ``name`` of a TOML description: checked here as the generator checks it, since it
    names a folder and a module before the generator reads the rest."""
    try:
        name = tomllib.loads(toml_text).get("name")
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{where}: is not valid TOML: {error}") from None
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(f"{where}: name: must be a lowercase identifier (letters, digits, _), "
                         f"got {name!r}")
    return name


def read_description(path, **options) -> Description:
    """A description file as a :class:`Description` (its text, not its path).

    ``options`` are the import options of a URDF (base and tip link, name); a TOML file takes
    none.
    """
    path = validation.path(path, "path")
    form = FORMATS.get(path.suffix.lower())
    if form is None:
        raise ValueError(f"path: expected a description file ending in "
                         f"{' or '.join(FORMATS)}, got {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ValueError(f"{path}: cannot be read: {error.strerror}") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: is not UTF-8 text") from None
    if form == "toml" and options:
        raise TypeError(f"options: a TOML description takes no import options, got "
                        f"{sorted(options)}")
    toml_text = text if form == "toml" else description_from_urdf(text, options)
    return Description(form, text, tuple(sorted(options.items())), toml_text,
                       _robot_name(toml_text, path))


# Entries ------------------------------------------------------------------------------------
def _entries(prefix: str) -> list:
    """Published entries whose module name starts with ``prefix``, newest first."""
    root = cache_dir()
    if not root.is_dir():
        return []
    found = [path for path in root.glob(f"{prefix}*") if (path / _ENTRY).is_file()]
    return sorted(found, key=lambda path: (path / _ENTRY).stat().st_mtime, reverse=True)


def _read_entry(folder: Path) -> dict:
    return json.loads((folder / _ENTRY).read_text(encoding="utf-8"))


_loaded: dict = {}


def _import(folder: Path):
    """The module of a published entry (imported once per process)."""
    module_name = folder.name
    if module_name in _loaded:
        return _loaded[module_name]
    path = folder / (module_name + sysconfig.get_config_var("EXT_SUFFIX"))
    spec = importlib.util.spec_from_file_location(module_name, path)
    if spec is None or not path.is_file():
        raise BuildError(f"{folder}: the cache entry holds no module for this Python "
                         f"({path.name}); delete the folder to rebuild it")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules[module_name] = module
    _loaded[module_name] = module
    return module


def _buildable(needs_generator: bool) -> BuildError | None:
    """Why a model cannot be built here (None: it can)."""
    try:
        if needs_generator:
            for name in GENERATOR_MODULES:
                if importlib.util.find_spec(name) is None:
                    raise BuildError(f"generating a model needs {name}, part of the '{EXTRA}' "
                                     f"extra: {INSTALL_EXTRA}")
        _build.check_toolchain()
    except BuildError as error:
        return error
    return None


def _module_of(robot: str, key_inputs: dict, toolchain_inputs: dict) -> str:
    return (f"_{robot}_{_digest({**key_inputs, **_import_target()})}"
            f"_{_digest(toolchain_inputs)}")


def load_description(description: Description, progress: bool = True, origin=None):
    """The compiled module of a description: imported from the cache, built into it first if
    needed (``origin``: the file it was read from, named in the errors of a build). Returns
    ``(module, entry folder)``."""
    validation.instance(description, "description", Description)
    progress = validation.flag(progress, "progress")
    key_inputs = description.key_inputs()
    prefix = f"_{description.robot}_{_digest({**key_inputs, **_import_target()})}_"
    problem = _buildable(needs_generator=True)
    if problem is not None:
        entries = _entries(prefix)
        if not entries:
            raise problem
        return _import(entries[0]), entries[0]
    module_name = _module_of(description.robot, key_inputs, description.toolchain_inputs())

    def build(staging: Path):
        _generate_into(description, staging, progress, origin)

    inputs = {"key": key_inputs, "toolchain": description.toolchain_inputs()}
    folder = _ensure(module_name, description.robot, inputs, build, progress,
                     {"format": description.format, "options": [list(p) for p in description.options]})
    return _import(folder), folder


def _generated_sha256(folder: Path) -> str:
    """sha256 over a generated folder's files (the manifest's timing line aside: the
    manifest's file hashes cover everything else)."""
    files = [p for p in folder.iterdir() if p.is_file() and p.name != "manifest.json"]
    return _hash_files(files, folder)


def load_generated(folder, progress: bool = True):
    """The compiled module of a generated robot folder (``kr16-models generate --output``):
    imported from the cache, compiled into it first if needed. Returns ``(module, entry
    folder)``."""
    folder = validation.path(folder, "folder")
    progress = validation.flag(progress, "progress")
    manifest = _build.read_manifest(folder)
    robot = manifest["robot"]
    key_inputs = {"format": "generated", "sha256": _generated_sha256(folder)}
    toolchain_inputs = {"cython": _version("Cython"), **_build.toolchain()}
    problem = _buildable(needs_generator=False)
    if problem is not None:
        entries = _entries(f"_{robot}_{_digest({**key_inputs, **_import_target()})}_")
        if not entries:
            raise problem
        return _import(entries[0]), entries[0]
    module_name = _module_of(robot, key_inputs, toolchain_inputs)

    def build(staging: Path):
        shutil.copytree(folder, staging / "generated" / robot)

    entry = _ensure(module_name, robot, {"key": key_inputs, "toolchain": toolchain_inputs},
                    build, progress, {"format": "generated"})
    return _import(entry), entry


def find_built(robot: str):
    """The newest entry of a robot of that name that this interpreter can import:
    ``(module, entry folder)``, or None."""
    validation.text(robot, "robot")
    target = _import_target()
    for folder in _entries(f"_{robot}_"):
        try:
            entry = _read_entry(folder)
        except (OSError, json.JSONDecodeError):
            continue
        if entry.get("robot") == robot and entry.get("import_target") == target:
            return _import(folder), folder
    return None


def description_of(folder: Path) -> Description | None:
    """The description an entry was built from (None for a generated folder's entry)."""
    folder = validation.existing_folder(folder, "folder")
    entry = _read_entry(folder)
    if entry.get("format") not in FORMATS.values():
        return None
    source = folder / "source" / f"{entry['robot']}.{entry['format']}"
    text = source.read_text(encoding="utf-8")
    options = tuple(tuple(pair) for pair in entry.get("options", ()))
    toml_text = text if entry["format"] == "toml" else description_from_urdf(text, dict(options))
    return Description(entry["format"], text, options, toml_text, entry["robot"])


def entry_folder(module_name: str) -> Path | None:
    """The published entry of a module name, or None."""
    if not validation.text(module_name, "module_name").isidentifier():
        raise ValueError(f"module_name: expected a module name (an identifier), got "
                         f"{module_name!r:.80}")
    folder = cache_dir() / module_name
    return folder if (folder / _ENTRY).is_file() else None


def import_entry(module_name: str):
    """The module of a published entry, by module name (ValueError if it is not built here)."""
    folder = entry_folder(module_name)
    if folder is None:
        raise ValueError(f"robot: {module_name} is not in this machine's cache ({cache_dir()}); "
                         "it was compiled from a generated folder: build that folder here "
                         "with `kr16-models build DIR`, or load the arm with "
                         "Robot.from_description, whose robots rebuild anywhere")
    return _import(folder)


# Building -----------------------------------------------------------------------------------
def _generate_into(description: Description, staging: Path, progress: bool,
                   origin=None) -> None:
    """Write the description and its generated folder into a staging folder."""
    robot = description.robot
    source = staging / "source"
    source.mkdir()
    (source / f"{robot}.{description.format}").write_text(description.text, encoding="utf-8")
    toml_path = source / f"{robot}.toml"
    if description.format != "toml":
        toml_path.write_text(description.toml, encoding="utf-8")
    loaded = _validated(toml_path, origin or f"{robot} description")
    pipeline, writer = generator("pipeline"), generator("writer")
    start = time.perf_counter()
    files = pipeline.generate(loaded, pipeline.Progress(robot, progress))
    writer.write_robot(staging / "generated" / robot, files, time.perf_counter() - start)


def _validated(toml_path: Path, origin):
    """The generator's Description of a staged file; its errors name ``origin``, the file
    the user wrote, not the staged copy."""
    try:
        return generator("description").load(toml_path)
    except ValueError as error:
        raise ValueError(str(error).replace(str(toml_path), str(origin))) from None


def _compile_into(staging: Path, robot: str, module_name: str, progress: bool) -> None:
    """Compile ``staging/generated/<robot>/`` into ``staging/<module_name>.<abi>.so``."""
    folder = staging / "generated" / robot
    manifest = _build.read_manifest(folder)
    work = staging / "work"
    work.mkdir()
    # The module's init function is named after the module: compile a copy of the wrapper
    # named like the entry.
    wrapper = work / f"{module_name}.pyx"
    shutil.copyfile(folder / manifest["extension"], wrapper)
    extension = _build.robot_extension(folder, module_name, extension_source=wrapper)
    if progress:
        print(f"[{robot}] compiling {module_name} ...", end="", flush=True, file=sys.stderr)
    start = time.perf_counter()
    _build.compile_extension(extension, staging, work, [folder, _PACKAGE.parent], quiet=True)
    if progress:
        print(f" {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)
    shutil.rmtree(work)


def _process_alive(pid: int) -> bool:
    if os.name == "nt":  # os.kill(pid, 0) would end the process there: assume it lives
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _staging_tag() -> str:
    return f"{socket.gethostname().replace('.', '-')}.{os.getpid()}"


def _remove_abandoned_staging(staging_root: Path, module_name: str) -> None:
    """Remove the staging folders of this module left by builds on this host whose process
    is gone (killed mid-build); another process's live build is never touched."""
    host = socket.gethostname().replace(".", "-")
    for folder in staging_root.glob(f"{module_name}.*"):
        parts = folder.name[len(module_name) + 1:].split(".")
        if len(parts) == 3 and parts[0] == host and parts[1].isdigit() \
                and int(parts[1]) != os.getpid() and not _process_alive(int(parts[1])):
            shutil.rmtree(folder, ignore_errors=True)


@contextmanager
def _lock(path: Path):
    """An exclusive lock on ``path`` (released when the process ends, however it ends)."""
    try:
        import fcntl
    except ImportError:  # Windows: the staging protocol alone keeps builds apart
        yield
        return
    with open(path, "a+b") as stream:
        fcntl.flock(stream.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(stream.fileno(), fcntl.LOCK_UN)


def publish(staging: Path, target: Path) -> Path:
    """Rename a complete staging folder to its entry; if another process published the entry
    first, remove this staging folder (only it) and keep theirs. Returns the entry."""
    staging = validation.existing_folder(staging, "staging")
    target = validation.path(target, "target")
    try:
        os.rename(staging, target)
    except OSError:
        if not (target / _ENTRY).is_file():
            raise
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _ensure(module_name: str, robot: str, inputs: dict, write_sources, progress: bool,
            extra: dict) -> Path:
    """The published entry of ``module_name``, built first if absent (see the module's
    documentation for the staging protocol)."""
    root = cache_dir()
    target = root / module_name
    if (target / _ENTRY).is_file():
        return target
    staging_root = root / ".staging"
    staging_root.mkdir(parents=True, exist_ok=True)
    with _lock(staging_root / f"{module_name}.lock"):
        if (target / _ENTRY).is_file():  # built by another process while this one waited
            return target
        _remove_abandoned_staging(staging_root, module_name)
        staging = staging_root / f"{module_name}.{_staging_tag()}.{uuid.uuid4().hex[:8]}"
        staging.mkdir()
        try:
            write_sources(staging)
            _compile_into(staging, robot, module_name, progress)
            entry = {"robot": robot, "module": module_name, **extra,
                     "import_target": _import_target(), **inputs,
                     "built": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}
            (staging / _ENTRY).write_text(json.dumps(entry, indent=2, sort_keys=True) + "\n",
                                          encoding="utf-8")
            return publish(staging, target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
