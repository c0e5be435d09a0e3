"""The ``kr16-models`` command line.

    kr16-models generate [ROBOT|FILE ...]   regenerate generated/<robot>/ (all shipped robots by default)
    kr16-models build DIR|FILE ...          compile generated folders (or descriptions) into the per-user cache
    kr16-models check [ROBOT ...]           exit 1 if generated/ is not what the generator produces
    kr16-models verify [ROBOT ...]          compare the compiled module with the numpy reference
    kr16-models latex ROBOT ENTRY           print one equation (T_0_6[1,4], M[1,1], ...) as LaTeX
    kr16-models export [ROBOT ...]          the whole model as a LaTeX document (and PDF)
    kr16-models demo                        a short tour of the KR16 models
    kr16-models study [ROBOT] [--output F]  the study's figures and report (default ./study-<robot>)
    kr16-models workspace [ROBOT] --samples 1e9  envelope and volume from sampled states (Dask)
    kr16-models dataset OUTPUT --samples 1e6  (q, qd, qdd, tau) into a Zarr store (Dask)
    kr16-models identify DATASET            base parameters from a data set, by a TSQR (Dask)
    kr16-models import-urdf FILE [--base LINK] [--tip LINK] [--name NAME] [--output FILE]
                                            a description (chain form) of a URDF arm
    kr16-models --version

A user error (a bad argument, an unknown robot, an output that cannot be written, a missing
optional dependency) is one line on stderr, ``error: ...``, and exit status 2; a
failed check or verification exits with 1. Long commands report their steps on stderr
(:mod:`kr16_models.progress`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from importlib import metadata
from pathlib import Path

from kr16_models.build import INSTALL_EXTRA, BuildError

from . import __version__, set_sympy_cache_size

#: The shipped descriptions (read without the generator, which needs SymPy).
DESCRIPTIONS_DIR = Path(__file__).resolve().parent / "descriptions"

def _descriptions():
    """kr16_models.generator.description, imported on first use: it needs SymPy (the `generate` extra),
    which the commands that only read compiled robots (verify, study, demo, build of a
    generated folder) do without."""
    try:
        from . import description
    except ModuleNotFoundError as error:
        if error.name != "sympy":
            raise
        raise UsageError(f"this command needs sympy, part of the 'generate' extra: "
                         f"{INSTALL_EXTRA}") from None
    return description


def _shipped() -> list:
    """Names of the shipped descriptions, sorted (as kr16_models.generator.description.shipped)."""
    return sorted(path.stem for path in DESCRIPTIONS_DIR.glob("*.toml"))


#: Exit status of a user error (bad arguments, unknown robot, unwritable output, missing extra).
USAGE_ERROR = 2


class UsageError(Exception):
    """A mistake in how a command was called or in what it was given: :func:`main` prints it as
    one line on stderr and exits with status 2. Every subcommand reports user errors this way
    (or through the argument types below, which argparse turns into the same one line)."""


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as UsageError (one line, no usage block); the subcommands'
    parsers are of this class too."""

    def error(self, message):
        # "argument --states: expected ..." -> "--states: expected ...", as the commands say it.
        raise UsageError(f"{message.removeprefix('argument ')} (see `{self.prog} --help`)")


# Argument types: checked when the command line is read, before any work. -------------------
def positive_int(text: str) -> int:
    """An integer >= 1 (--states, --jobs)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {value}")
    return value


def nonnegative_int(text: str) -> int:
    """An integer >= 0 (--seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def state_count(text: str) -> int:
    """A number of states >= 1, written 1000000, 1e6 or 2**20 (--samples, --chunk)."""
    try:
        base, _, power = text.partition("**")
        value = float(int(base) ** int(power)) if power else float(text)
    except (ValueError, OverflowError):
        raise argparse.ArgumentTypeError(f"expected a number of states, got {text!r}") from None
    if not (value >= 1 and value == int(value)):
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    return int(value)


def _real(text: str, low: float, inclusive: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (value >= low if inclusive else value > low) or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number {'>=' if inclusive else '>'} "
                                         f"{low:g}, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (--cell)."""
    return _real(text, 0.0, inclusive=False)


def nonnegative_float(text: str) -> float:
    """A finite number >= 0 (--noise)."""
    return _real(text, 0.0, inclusive=True)


def output_folder(text: str) -> Path:
    """A folder that exists or can be created: its nearest existing ancestor is a writable
    folder (so that a command fails before its work, not after)."""
    path = Path(text)
    existing = path
    while not existing.exists() and existing.parent != existing:
        existing = existing.parent
    if not existing.is_dir():
        raise argparse.ArgumentTypeError(f"cannot write into {text}: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"cannot write into {text}: {existing} is not writable")
    return path


def _shipped_text() -> str:
    return ", ".join(_shipped())


def description_name(text: str) -> str:
    """A shipped robot's name or a description file."""
    path = Path(text)
    if path.suffix or path.exists() or text in _shipped():
        return text
    raise argparse.ArgumentTypeError(f"unknown robot {text!r}: the shipped robots are "
                                     f"{_shipped_text()} (or give a description file, .toml)")


def built_robots() -> list:
    """Names of the robots compiled into this installation."""
    try:
        from kr16_models.robot import available
    except ImportError as error:
        raise UsageError(f"the compiled extensions of kr16_models cannot be imported ({error}): "
                         "build them with `pip install -e .` or `python setup.py build_ext "
                         "--inplace`") from None
    return available()


def built_robot(text: str) -> str:
    """A robot compiled into this installation (verify, study)."""
    built = built_robots()
    if text in built:
        return text
    shipped = _shipped()
    more = "" if text not in shipped else f" ({text} is shipped but not built)"
    raise argparse.ArgumentTypeError(
        f"unknown robot {text!r}{more}: the built robots are {', '.join(built) or 'none'}; "
        f"shipped: {', '.join(shipped)}")


def _version() -> str:
    """This package's version and those of the libraries its output depends on."""
    parts = []
    for library in ("sympy", "numpy"):
        try:
            parts.append(f"{library} {metadata.version(library)}")
        except metadata.PackageNotFoundError:
            pass
    return f"kr16-models {__version__} ({', '.join(parts)})"


def _in_source_tree() -> bool:
    return (Path(__file__).resolve().parent.parent / "pyproject.toml").is_file()


def default_output() -> Path:
    """generated/ of the source tree this package lives in, else ./generated."""
    if _in_source_tree():
        return Path(__file__).resolve().parent.parent / "generated"
    return Path.cwd() / "generated"


def _load_all(names) -> list:
    return [_descriptions().load(name) for name in (names or _shipped())]


def cmd_generate(args) -> int:
    from .pipeline import generate_all
    from .writer import writable_problem, write_robot

    start = time.perf_counter()
    loaded = _load_all(args.robots)  # validate every description before writing anything
    problem = writable_problem(args.output)  # and the output, before any derivation
    if problem:
        raise UsageError(f"--output: {problem}")
    # Every robot is generated before any is written.
    for description, (files, seconds) in zip(loaded, generate_all(loaded, not args.quiet,
                                                                   args.jobs)):
        changed = write_robot(args.output / description.name, files, seconds)
        print(f"{description.name}: {'written' if changed else 'up to date'} "
              f"({args.output / description.name})")
    print(f"done in {time.perf_counter() - start:.1f} s")
    return 0


def cmd_check(args) -> int:
    from .pipeline import generate_all
    from .writer import differences

    from kr16_models.layout import leftovers

    if not args.output.is_dir():
        where = ("the generated/ folder of this source tree" if _in_source_tree()
                 else "./generated (kr16-models is installed, not run from a source tree)")
        raise UsageError(f"nothing to compare against: {args.output} is not a folder; check "
                         f"compares the generator's output with {where}: run it in a source "
                         "tree or give --output FOLDER")
    if not args.quiet:
        print(f"comparing the generator's output with {args.output}")
    status = 0
    loaded = _load_all(args.robots)
    for leftover in leftovers(args.output):
        print(f"{leftover}: left by an interrupted `kr16-models generate` (the next generate "
              "removes it)")
        status = 1
    for description, (files, _) in zip(loaded, generate_all(loaded, not args.quiet, args.jobs)):
        folder = args.output / description.name
        different = differences(folder, files)
        if different:
            print(f"{description.name}: {folder} is out of date, first differing file: "
                  f"{different[0]} (run `kr16-models generate {description.name}`)")
            status = 1
        else:
            print(f"{description.name}: up to date")
    return status


def _generated_folders(path: Path) -> list:
    """The robot folders to build: ``path`` itself (DIR/<robot>/) or every robot folder in it
    (DIR/), each checked against its manifest."""
    from kr16_models.layout import LayoutError, folder_problem, robot_folders

    if (path / "manifest.json").is_file():
        problem = folder_problem(path)
        if problem:
            raise UsageError(f"{problem}: regenerate it with `kr16-models generate`")
        return [path]
    try:
        folders = list(robot_folders(path).values())
    except LayoutError as error:
        raise UsageError(str(error)) from None
    if not folders:
        raise UsageError(f"{path}: holds no generated robot folder (manifest.json): write one "
                         "with `kr16-models generate FILE --output DIR`")
    return folders


def cmd_build(args) -> int:
    """Compile each generated folder (DIR/<robot>/ or a folder holding such folders, as
    ``generate --output DIR`` writes them) or description file into the per-user cache."""
    from kr16_models import cache

    for path in args.paths:
        try:
            if path.is_file():
                entries = [cache.load_description(cache.read_description(path), not args.quiet,
                                                  origin=path)[1]]
            else:
                entries = [cache.load_generated(folder, not args.quiet)[1]
                           for folder in _generated_folders(path)]
        except (TypeError, ValueError) as error:
            raise UsageError(str(error)) from None
        for entry in entries:
            robot = json.loads((entry / "entry.json").read_text(encoding="utf-8"))["robot"]
            print(f"{robot}: {entry} (Robot({robot!r}) loads it)")
    return 0


def cmd_verify(args) -> int:
    from kr16_models.verify import verify

    return verify(args.robots or None, states=args.states, seed=args.seed)


def cmd_latex(args) -> int:
    from .emit_latex import EntryError, entry_latex
    from .models import Models

    models = Models(_descriptions().load(args.robot))
    try:
        print(entry_latex(models, args.entry, simplify=args.simplify, plain=args.text))
    except EntryError as error:
        raise UsageError(str(error)) from None
    return 0


def cmd_export(args) -> int:
    """Write equations.tex into generated/<robot>/ (as `generate` does) and, when a LaTeX
    engine is installed, build the PDF into the output folder."""
    import shutil
    import subprocess

    from .pipeline import generate_all
    from .writer import write_robot

    status = 0
    loaded = _load_all(args.robots)
    for description, (files, seconds) in zip(loaded, generate_all(loaded, not args.quiet)):
        write_robot(args.generated / description.name, files, seconds)
        tex = args.generated / description.name / "equations.tex"
        print(f"{description.name}: {tex}")
        engine = shutil.which("pdflatex")
        if engine is None:
            print("  no pdflatex found: install a LaTeX engine to build the PDF "
                  "(Debian/Ubuntu: apt-get install texlive-latex-base)")
            continue
        folder = args.output / description.name
        folder.mkdir(parents=True, exist_ok=True)
        result = subprocess.run([engine, "-interaction=nonstopmode", "-halt-on-error",
                                 f"-output-directory={folder}", str(tex)],
                                capture_output=True, text=True)
        if result.returncode:
            print(f"  pdflatex failed:\n{result.stdout[-2000:]}", file=sys.stderr)
            status = 1
        else:
            print(f"  {folder / 'equations.pdf'}")
    return status


def cmd_demo(args) -> int:
    from kr16_models.demo import main as demo

    return demo()


def cmd_study(args) -> int:
    from kr16_models import plots
    from kr16_models.progress import Progress

    try:
        plots.require_matplotlib()  # before any work, and before the folder is made
    except ImportError as error:
        raise UsageError(str(error)) from None
    from kr16_models.study import run_study

    progress = Progress(args.robot, enabled=not args.quiet)
    result = run_study(args.robot, args.output or Path(f"study-{args.robot}"), progress=progress)
    print(f"{len(result.files)} files written to {result.folder} "
          f"({result.timings['total']:.1f} s)")
    return 0


def _distributed():
    """kr16_models.distributed, or a UsageError naming the extra it needs."""
    try:
        from kr16_models import distributed
    except ImportError as error:
        raise UsageError(f"this command runs on Dask ({error}): install the extra with "
                         "`pip install kr16-models[dask]`") from None
    return distributed


def cmd_workspace(args) -> int:
    from kr16_models.progress import Progress
    from kr16_models.robot import Robot

    start = time.perf_counter()
    result = _distributed().workspace(Robot(args.robot), args.samples, args.cell, args.chunk,
                                      args.seed, scheduler=args.scheduler,
                                      progress=Progress(args.robot, enabled=not args.quiet))
    print(result.report())
    print(f"done in {time.perf_counter() - start:.1f} s")
    return 0


def cmd_dataset(args) -> int:
    from kr16_models.progress import Progress
    from kr16_models.robot import Robot

    start = time.perf_counter()
    _distributed().write_dataset(Robot(args.robot), args.output, args.samples, args.chunk,
                                 args.seed, args.noise, scheduler=args.scheduler,
                                 progress=Progress(args.robot, enabled=not args.quiet))
    print(f"{args.output}: {args.samples} states of {args.robot} in chunks of {args.chunk} "
          f"({time.perf_counter() - start:.1f} s)")
    return 0


def cmd_identify(args) -> int:
    from kr16_models.progress import Progress

    distributed = _distributed()
    try:
        distributed.open_dataset(args.dataset)
    except ValueError as error:
        raise UsageError(str(error).replace("path: ", "DATASET: ", 1)) from None
    fit = distributed.identify_dataset(args.dataset, chunk=args.chunk, scheduler=args.scheduler,
                                       progress=Progress(enabled=not args.quiet))
    print(fit.report())
    return 0


def cmd_import_urdf(args) -> int:
    """Write the description of a URDF arm; nothing is written unless it imports and the
    description it gives loads."""
    import tempfile
    import tomllib

    from .description import DescriptionError, load
    from .urdf import URDFError, import_urdf

    try:
        text = import_urdf(args.urdf, args.base, args.tip, args.name)
    except URDFError as error:
        raise UsageError(str(error)) from None
    output = args.output or Path(tomllib.loads(text)["name"] + ".toml")
    output.parent.mkdir(parents=True, exist_ok=True)
    handle, staging = tempfile.mkstemp(dir=output.parent, prefix=f".{output.name}.", suffix=".toml")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        loaded = load(staging)  # the written description must load
        os.replace(staging, output)
    except DescriptionError as error:
        os.unlink(staging)
        reason = str(error)[len(f"{error.path}: {error.field}: "):]
        raise UsageError(f"{args.urdf}: gives an invalid description: {error.field}: "
                         f"{reason}") from None
    except BaseException:
        os.unlink(staging)
        raise
    print(f"{loaded.name}: {loaded.n} joints, written to {output}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The command line: every subcommand's parser is a :class:`_Parser`, so that argparse's
    errors are one line, and its arguments are typed by the checks above."""
    parser = _Parser(prog="kr16-models", description=__doc__.split("\n\n")[0])
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    jobs_help = "robots generated side by side (default: one per CPU)"

    generate = sub.add_parser("generate", help="regenerate generated/<robot>/ from descriptions")
    generate.add_argument("robots", nargs="*", type=description_name,
                          help="shipped robot names or description files")
    generate.add_argument("--output", type=output_folder, default=default_output())
    generate.add_argument("--quiet", action="store_true")
    generate.add_argument("--jobs", type=positive_int, help=jobs_help)
    generate.set_defaults(run=cmd_generate)

    build = sub.add_parser("build", help="compile generated folders or descriptions into the "
                           "per-user cache (kr16_models.cache)")
    build.add_argument("paths", nargs="+", type=Path,
                       help="DIR/<robot>/, DIR, or a description file")
    build.add_argument("--quiet", action="store_true")
    build.set_defaults(run=cmd_build)

    check = sub.add_parser("check", help="is generated/ what the generator produces?")
    check.add_argument("robots", nargs="*", type=description_name)
    check.add_argument("--output", type=Path, default=default_output(),
                       help="the folder compared with (default: generated/ of the source tree)")
    check.add_argument("--quiet", action="store_true")
    check.add_argument("--jobs", type=positive_int, help=jobs_help)
    check.set_defaults(run=cmd_check)

    verify = sub.add_parser("verify", help="compare the compiled kernels with the numpy reference")
    verify.add_argument("robots", nargs="*", type=built_robot)
    verify.add_argument("--states", type=positive_int, default=1000)
    verify.add_argument("--seed", type=nonnegative_int, default=0)
    verify.set_defaults(run=cmd_verify)

    latex = sub.add_parser("latex", help="print one equation as LaTeX (1-based indices)")
    latex.add_argument("robot", type=description_name,
                       help="robot name or description file, e.g. kr16")
    latex.add_argument("entry", help="T_2_3, T_0_6[1,4], J[1,1], M[1,1], C[1,2], "
                       "Gamma[1,2,3], Q[2], F[1], Y[1,4], tau[1], IK[1] (an IK step)")
    latex.add_argument("--text", action="store_true", help="plain text instead of LaTeX")
    latex.add_argument("--simplify", action="store_true",
                       help="expanded and collected by parameter (slow for M[1,1]: ~20 s)")
    latex.set_defaults(run=cmd_latex)

    export = sub.add_parser("export", help="write generated/<robot>/equations.tex; build the PDF "
                            "when pdflatex is installed")
    export.add_argument("robots", nargs="*", type=description_name)
    export.add_argument("--generated", type=output_folder, default=default_output())
    export.add_argument("--output", type=output_folder, default=Path("build/latex"))
    export.add_argument("--quiet", action="store_true")
    export.set_defaults(run=cmd_export)

    demo = sub.add_parser("demo", help="a short tour of the KR16 models")
    demo.set_defaults(run=cmd_demo)

    study = sub.add_parser("study", help="run the KR16 study: figures and report.md into a folder")
    study.add_argument("robot", nargs="?", default="kr16", type=built_robot)
    study.add_argument("--output", type=output_folder,
                       help="output folder (default ./study-<robot>)")
    study.add_argument("--quiet", action="store_true", help="no progress lines")
    study.set_defaults(run=cmd_study)

    scheduler = {"metavar": "ADDRESS", "help": "a running Dask scheduler (tcp://host:8786); "
                 "default: the local cores, in threads"}
    workspace = sub.add_parser("workspace", help="working volume and envelope of the wrist "
                               "point from sampled states, on Dask")
    workspace.add_argument("robot", nargs="?", default="kr16", type=built_robot)
    workspace.add_argument("--samples", type=state_count, default=10**8,
                           help="sampled states (default 1e8)")
    workspace.add_argument("--cell", type=positive_float, default=0.005,
                           help="cell size in m (default 0.005)")
    workspace.add_argument("--chunk", type=state_count, default=2**19, help="states per task")
    workspace.add_argument("--seed", type=nonnegative_int, default=0)
    workspace.add_argument("--scheduler", **scheduler)
    workspace.add_argument("--quiet", action="store_true", help="no progress lines")
    workspace.set_defaults(run=cmd_workspace)

    dataset = sub.add_parser("dataset", help="a data set of (q, qd, qdd, tau) into a Zarr store, "
                             "on Dask")
    dataset.add_argument("output", type=output_folder, help="the Zarr store (a folder; replaced)")
    dataset.add_argument("--robot", default="kr16", type=built_robot)
    dataset.add_argument("--samples", type=state_count, default=10**6)
    dataset.add_argument("--chunk", type=state_count, default=2**16, help="states per chunk")
    dataset.add_argument("--seed", type=nonnegative_int, default=0)
    dataset.add_argument("--noise", type=nonnegative_float, default=0.0,
                         help="standard deviation of the torque noise (N m)")
    dataset.add_argument("--scheduler", **scheduler)
    dataset.add_argument("--quiet", action="store_true", help="no progress lines")
    dataset.set_defaults(run=cmd_dataset)

    identify = sub.add_parser("identify", help="base parameters from a data set of `dataset`, "
                              "by a TSQR over its chunks, on Dask")
    identify.add_argument("dataset", type=Path)
    identify.add_argument("--chunk", type=state_count, default=2**13, help="states per task")
    identify.add_argument("--scheduler", **scheduler)
    identify.add_argument("--quiet", action="store_true", help="no progress lines")
    identify.set_defaults(run=cmd_identify)

    urdf = sub.add_parser("import-urdf", help="write a description (chain form) of a URDF arm")
    urdf.add_argument("urdf", type=Path, help="URDF file (xacro expanded)")
    urdf.add_argument("--base", help="first link of the chain (default: the root link)")
    urdf.add_argument("--tip", help="last link: fixed joints after the last moving joint "
                      "become the tool (default: the deepest leaf)")
    urdf.add_argument("--name", help="robot name (default: the URDF robot name, as an "
                      "identifier)")
    urdf.add_argument("--output", type=Path, help="description file (default ./<name>.toml)")
    urdf.set_defaults(run=cmd_import_urdf)
    return parser


def main(argv=None) -> int:
    """Run one subcommand; user errors are one line on stderr and exit status 2."""
    if "sympy" not in sys.modules:  # the commands import SymPy when they need it
        set_sympy_cache_size(os.environ)
    args = None
    try:
        args = build_parser().parse_args(argv)
        return args.run(args)
    except (UsageError, BuildError) as error:
        print(f"error: {error}", file=sys.stderr)
        return USAGE_ERROR
    except ModuleNotFoundError as error:
        if error.name != "sympy":
            raise
        command = f"`kr16-models {args.command}`" if args is not None else "this command"
        print(f"error: {command} needs sympy, part of the 'generate' extra: {INSTALL_EXTRA}",
              file=sys.stderr)
        return USAGE_ERROR
    except ValueError as error:
        # A DescriptionError (a ValueError) can only come from the loaded description module.
        loaded = sys.modules.get(f"{__package__}.description")
        if loaded is None or not isinstance(error, loaded.DescriptionError):
            raise
        print(f"error: {error}", file=sys.stderr)
        return USAGE_ERROR
    except OSError as error:  # an output that cannot be written, an input that cannot be read
        where = f": {error.filename}" if error.filename else ""
        print(f"error: {error.strerror or error}{where}", file=sys.stderr)
        return USAGE_ERROR
    except KeyboardInterrupt:
        # generate and export write each robot's folder atomically (generator/writer.py).
        writes = args is not None and args.command in ("generate", "export")
        print("interrupted" + (": generated/ was left as it was" if writes else ""),
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
