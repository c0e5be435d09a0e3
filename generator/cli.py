"""The ``kr16-models`` command line.

    kr16-models generate [ROBOT|FILE ...]   regenerate generated/<robot>/ (all shipped robots by default)
    kr16-models check [ROBOT ...]           exit 1 if generated/ is not what the generator produces
    kr16-models verify [ROBOT ...]          compare the compiled module with the numpy reference
    kr16-models latex ROBOT ENTRY           print one equation (T_0_6[1,4], M[1,1], ...) as LaTeX
    kr16-models export [ROBOT ...]          the whole model as a LaTeX document (and PDF)
    kr16-models demo                        a short tour of the KR16 models
    kr16-models study [ROBOT] [--output F]  the study's figures and report (default ./study-<robot>)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import description as descriptions
from .description import DescriptionError


def default_output() -> Path:
    """generated/ of the source tree this package lives in, else ./generated."""
    root = Path(__file__).resolve().parent.parent
    if (root / "pyproject.toml").is_file():
        return root / "generated"
    return Path.cwd() / "generated"


def _load_all(names) -> list:
    return [descriptions.load(name) for name in (names or descriptions.shipped())]


def cmd_generate(args) -> int:
    from .pipeline import generate_all
    from .writer import write_robot

    from .writer import writable_problem

    start = time.perf_counter()
    loaded = _load_all(args.robots)  # validate every description before writing anything
    problem = writable_problem(args.output)  # and the output, before any derivation
    if problem:
        print(f"error: --output: {problem}", file=sys.stderr)
        return 2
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

    status = 0
    loaded = _load_all(args.robots)
    for leftover in leftovers(args.output):
        print(f"{leftover}: left by an interrupted `kr16-models generate` (the next generate "
              "removes it)")
        status = 1
    for description, (files, _) in zip(loaded, generate_all(loaded, not args.quiet, args.jobs)):
        different = differences(args.output / description.name, files)
        if different:
            print(f"{description.name}: generated/ is out of date, first differing file: "
                  f"{different[0]} (run `kr16-models generate {description.name}`)")
            status = 1
        else:
            print(f"{description.name}: up to date")
    return status


def cmd_verify(args) -> int:
    from kr16_models.verify import verify

    return verify(args.robots or None, states=args.states, seed=args.seed)


def cmd_latex(args) -> int:
    from .emit_latex import EntryError, entry_latex
    from .models import Models

    models = Models(descriptions.load(args.robot))
    try:
        print(entry_latex(models, args.entry, simplify=args.simplify, plain=args.text))
    except EntryError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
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
    from kr16_models.study import run_study

    result = run_study(args.robot, args.output or Path(f"study-{args.robot}"))
    print(f"{len(result.files)} files written to {result.folder}")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="kr16-models", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    generate = sub.add_parser("generate", help="regenerate generated/<robot>/ from descriptions")
    generate.add_argument("robots", nargs="*", help="shipped robot names or description files")
    generate.add_argument("--output", type=Path, default=default_output())
    generate.add_argument("--quiet", action="store_true")
    generate.add_argument("--jobs", type=int, help="robots generated side by side (default: "
                          "one per CPU)")
    generate.set_defaults(run=cmd_generate)

    check = sub.add_parser("check", help="is generated/ what the generator produces?")
    check.add_argument("robots", nargs="*")
    check.add_argument("--output", type=Path, default=default_output())
    check.add_argument("--quiet", action="store_true")
    check.add_argument("--jobs", type=int, help="robots generated side by side (default: "
                       "one per CPU)")
    check.set_defaults(run=cmd_check)

    verify = sub.add_parser("verify", help="compare the compiled kernels with the numpy reference")
    verify.add_argument("robots", nargs="*")
    verify.add_argument("--states", type=int, default=1000)
    verify.add_argument("--seed", type=int, default=0)
    verify.set_defaults(run=cmd_verify)

    latex = sub.add_parser("latex", help="print one equation as LaTeX (1-based indices)")
    latex.add_argument("robot", help="robot name or description file, e.g. kr16")
    latex.add_argument("entry", help="T_2_3, T_0_6[1,4], J[1,1], M[1,1], C[1,2], "
                       "Gamma[1,2,3], Q[2], F[1], Y[1,4], tau[1], IK[1] (an IK step)")
    latex.add_argument("--text", action="store_true", help="plain text instead of LaTeX")
    latex.add_argument("--simplify", action="store_true",
                       help="expanded and collected by parameter (slow for M[1,1]: ~20 s)")
    latex.set_defaults(run=cmd_latex)

    export = sub.add_parser("export", help="write generated/<robot>/equations.tex; build the PDF "
                            "when pdflatex is installed")
    export.add_argument("robots", nargs="*")
    export.add_argument("--generated", type=Path, default=default_output())
    export.add_argument("--output", type=Path, default=Path("build/latex"))
    export.add_argument("--quiet", action="store_true")
    export.set_defaults(run=cmd_export)

    demo = sub.add_parser("demo", help="a short tour of the KR16 models")
    demo.set_defaults(run=cmd_demo)

    study = sub.add_parser("study", help="run the KR16 study: figures and report.md into a folder")
    study.add_argument("robot", nargs="?", default="kr16")
    study.add_argument("--output", type=Path, help="output folder (default ./study-<robot>)")
    study.set_defaults(run=cmd_study)

    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except DescriptionError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: generated/ was left as it was", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
