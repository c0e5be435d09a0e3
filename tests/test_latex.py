"""The exported LaTeX is the model: parsed back with SymPy's LaTeX parser, it evaluates to the
compiled kernels' values on random states.

SymPy's parser reads one-letter symbols with subscripts; before parsing, the project's
multi-letter notation is renamed one-to-one (``\\dot{q}_{i}`` -> ``v_{i}``, ``XX_{j}`` ->
``p_{k}`` with k the index in the parameter vector, ``g_{x}`` -> ``g_{1}``). The arithmetic
itself is parsed as printed.
"""

import math
import re
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from sympy.parsing.latex import parse_latex  # noqa: E402

from kr16_models import Robot  # noqa: E402
from kr16_models.model import PARAMETER_NAMES, PARAMETERS_PER_LINK  # noqa: E402

GENERATED = Path(__file__).resolve().parents[1] / "generated"
LATEX_ATOL = 1e-9
#: Parsing is slow (~60 ms a line): C is checked on a sample of entries and what they need.
CORIOLIS_SAMPLE = ("C_{1,1}", "C_{2,3}", "C_{6,5}")
#: How a continuation row of a broken equation opens.
CONTINUATION = "&\\quad"
#: The parameters as the document prints them (the Coulomb friction as Fc^{+}, Fc^{-}).
PRINTED_PARAMETERS = {"Fc^{+}": "Fc_pos", "Fc^{-}": "Fc_neg",
                      **{name: name for name in PARAMETER_NAMES if not name.startswith("Fc")}}
_PARAMETER = re.compile(r"\b(" + "|".join(map(re.escape, PRINTED_PARAMETERS)) + r")_\{(\d+)\}")


def parameter_index(printed: str, link: str) -> int:
    """Index in the parameter vector of a parameter printed ``printed`` of link ``link``."""
    return (PARAMETERS_PER_LINK * (int(link) - 1)
            + PARAMETER_NAMES.index(PRINTED_PARAMETERS[printed]))


def _rename(latex: str) -> str:
    latex = re.sub(r"\\ddot\{q\}_\{(\d+)\}", r"a_{\1}", latex)
    latex = re.sub(r"\\dot\{q\}_\{(\d+)\}", r"v_{\1}", latex)
    latex = re.sub(r"g_\{([xyz])\}", lambda m: f"g_{{{'xyz'.index(m.group(1)) + 1}}}", latex)
    return _PARAMETER.sub(lambda m: f"p_{{{parameter_index(m.group(1), m.group(2))}}}", latex)


def sections(text: str) -> dict:
    """{section title: [(lhs, rhs), ...]} of the align* blocks of the document; a long
    equation continues on rows that open with ``&\\quad``, joined here into one right-hand
    side."""
    result, title = {}, None
    for line in text.splitlines():
        row = line.strip()
        if line.startswith("\\section{"):
            title = line[len("\\section{"):-1]
            result[title] = []
        elif title is not None and row.startswith(CONTINUATION):
            lhs, rhs = result[title][-1]
            continued = row[len(CONTINUATION):].removesuffix("\\\\").strip()
            result[title][-1] = (lhs, rhs + " " + continued)
        elif "&=" in line and title is not None:
            lhs, rhs = row.removesuffix("\\\\").split("&=")
            result[title].append((lhs.strip(), rhs.strip()))
    return result


def needed(lines, targets):
    """The lines that ``targets`` (lhs labels) depend on, in document order: a textual scan of
    the temporaries ``t_{k}`` each right-hand side names."""
    definitions = dict(lines)
    keep, stack = set(), list(targets)
    while stack:
        label = stack.pop()
        if label not in keep:
            keep.add(label)
            stack += re.findall(r"t_\{\d+\}", definitions[label])
    return [(lhs, rhs) for lhs, rhs in lines if lhs in keep or lhs.startswith(("C_{", "S_{"))
            and "," not in lhs]


def parse(lines):
    """[(lhs, symbol assigned or None, parsed rhs)] of a sequence of assignments."""
    program = []
    for lhs, rhs in lines:
        expr = parse_latex(_rename(rhs))
        target = parse_latex(_rename(lhs)) if "," not in lhs and "[" not in lhs else None
        program.append((lhs, target if isinstance(target, sp.Symbol) else None, expr))
    return program


def evaluate(program, values: dict) -> dict:
    """Run a parsed sequence of assignments on numeric ``values`` ({Symbol: Float})."""
    out = {}
    for lhs, target, expr in program:
        for symbol in expr.free_symbols:
            if symbol not in values:
                values[symbol] = sp.Float(_notation_value(symbol, values))
        out[lhs] = float(expr.xreplace(values))
        if target is not None:
            values[target] = sp.Float(out[lhs])
    return out


def _notation_value(symbol, values):
    """C_{ij} = cos(q_i + q_j), S_{ij} = sin(q_i + q_j): the notation the document states."""
    match = re.fullmatch(r"([CS])_\{(\d+)\}", symbol.name)
    assert match, f"unknown symbol {symbol} in the exported LaTeX"
    angle = sum(values[sp.Symbol(f"q_{{{i}}}")] for i in match.group(2))
    return math.cos(angle) if match.group(1) == "C" else math.sin(angle)


def state_values(robot, q, qd):
    values = {}
    for i in range(robot.n):
        values[sp.Symbol(f"q_{{{i + 1}}}")] = sp.Float(q[i])
        values[sp.Symbol(f"v_{{{i + 1}}}")] = sp.Float(qd[i])
    for k, p in enumerate(robot.parameters.ravel()):
        values[sp.Symbol(f"p_{{{k}}}")] = sp.Float(p)
    gravity0 = robot.base[:3, :3].T @ robot.gravity
    for k in range(3):
        values[sp.Symbol(f"g_{{{k + 1}}}")] = sp.Float(gravity0[k])
    for r in range(3):
        for c in range(4):
            values[sp.Symbol(f"E_{{{r + 1}{c + 1}}}")] = sp.Float(robot.tool[r, c])
    return values


@pytest.mark.parametrize("name, models", [
    ("kr16", ("Tool", "Geometric", "Inertia", "Gravity", "Coriolis")),
    ("kr16_mdh", ("Tool", "Geometric", "Inertia", "Gravity", "Coriolis")),
])
def test_exported_equations_evaluate_to_the_kernels(name, models):
    robot = Robot(name)
    blocks = sections((GENERATED / name / "equations.tex").read_text())
    titles = {key.split(" ")[0]: key for key in blocks}
    programs = {key: parse(blocks[titles[key]] if key != "Coriolis" else
                           needed(blocks[titles[key]], CORIOLIS_SAMPLE)) for key in models}
    robot.base = np.eye(4)  # the document gives the pose and Jacobian in frame 0
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = robot.random_q(rng=rng)
        qd = rng.uniform(-1, 1, robot.n)
        values = state_values(robot, q, qd)
        expected = {"Tool": robot.fkine(q) @ np.linalg.inv(robot.tool), "Geometric": robot.jacob0(q),
                    "Inertia": robot.inertia(q), "Gravity": robot.gravload(q),
                    "Coriolis": robot.coriolis(q, qd)}
        for key, program in programs.items():
            results = evaluate(program, dict(values))
            entries = {lhs: v for lhs, v in results.items()
                       if lhs.startswith(("{}^{0}T", "J_", "M_", "Q_", "C_")) and
                       ("," in lhs or lhs.startswith("Q_"))}
            target = expected[key]
            size = {"Tool": 12, "Geometric": int(np.count_nonzero(target)),
                    "Coriolis": len(CORIOLIS_SAMPLE)}.get(key, target.size)
            assert len(entries) >= size, f"{name} {key}: {len(entries)} entries printed"
            scale = max(1.0, float(np.abs(target).max()))
            for lhs, value in entries.items():
                index = tuple(int(x) - 1 for x in re.findall(r"\d+", lhs.split("T", 1)[-1]))
                if key == "Tool":
                    index = index[-2:]
                assert abs(value - target[index]) <= LATEX_ATOL * scale, f"{name} {lhs}"


#: An overfull box narrower than this (TeX points) is invisible; anything wider runs off the page.
OVERFULL_TOLERANCE_PT = 1.0
_OVERFULL = re.compile(r"^Overfull \\[hv]box \(([\d.]+)pt too (?:wide|high)\) (.*)$", re.MULTILINE)


def overfull_boxes(log: str) -> list:
    """[(points, where)] of pdflatex's overfull box warnings."""
    return [(float(points), where) for points, where in _OVERFULL.findall(log)]


def test_overfull_boxes_are_read_from_the_log():
    log = ("Overfull \\hbox (2176.92442pt too wide) detected at line 488\n"
           "[]\\OT1/cmr/m/n/10 x\n"
           "Overfull \\hbox (0.5pt too wide) in paragraph at lines 12--14\n"
           "Underfull \\hbox (badness 10000) in paragraph at lines 3--4\n")
    assert overfull_boxes(log) == [(2176.92442, "detected at line 488"),
                                   (0.5, "in paragraph at lines 12--14")]


@pytest.mark.parametrize("name", sorted(p.name for p in GENERATED.iterdir() if p.is_dir()))
def test_document_compiles_and_fits_the_page(name, tmp_path):
    """The document builds with pdflatex and no box is wider than the text (pdflatex's log
    names every overfull box). .ci/run installs the TeX packages."""
    import shutil
    import subprocess

    engine = shutil.which("pdflatex")
    assert engine is not None, "pdflatex not found: apt-get install texlive-latex-base"
    source = GENERATED / name / "equations.tex"
    result = subprocess.run([engine, "-interaction=nonstopmode", "-halt-on-error",
                             f"-output-directory={tmp_path}", str(source)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:]
    pdf = (tmp_path / "equations.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and len(pdf) > 10000
    log = (tmp_path / "equations.log").read_text(errors="replace")
    wide = [(points, where) for points, where in overfull_boxes(log)
            if points > OVERFULL_TOLERANCE_PT]
    assert not wide, f"{name}: {len(wide)} boxes run off the page, widest {max(wide)}"


def test_entries_are_addressed_as_in_the_textbooks():
    from kr16_models.generator.description import load
    from kr16_models.generator.emit_latex import EntryError, entry_latex
    from kr16_models.generator.models import Models

    models = Models(load("kr16"))
    assert entry_latex(models, "M[6,6]", simplify=True) == "M_{6,6} = Ia_{6} + ZZ_{6}"
    pose = entry_latex(models, "T_0_6[3,4]")
    assert pose.startswith("{}^{0}T_{6}\\left[3,4\\right] = ") and "S_{23}" in pose
    friction = entry_latex(models, "F[1]")  # Fc+ H(qd) - Fc- H(-qd) + Fv qd
    for term in ("Fc^{+}_{1} H\\left(\\dot{q}_{1}\\right)",
                 "- Fc^{-}_{1} H\\left(- \\dot{q}_{1}\\right)", "Fv_{1} \\dot{q}_{1}"):
        assert term in friction, friction
    step = entry_latex(models, "IK[1]")
    assert "type 2" in step and "X = " in step
    assert entry_latex(models, "T_2_3", plain=True).startswith("{}^{2}T_{3} = Matrix(")
    for bad in ("M[7,1]", "X[1]", "T_1_3", "M", "IK[9]"):
        with pytest.raises(EntryError):
            entry_latex(models, bad)


@pytest.mark.parametrize("name", ["kr16", "kr16_arc_hw", "kr16_mdh", "puma560"])
def test_exported_base_parameters_reproduce_the_torques(name):
    """tau = Y_b beta with beta read from the document: the printed regrouping is exact (to
    the printed digits) for random parameter sets, and it is the runtime's regrouping."""
    from kr16_models.identification import base_parameters

    robot = Robot(name)
    lines = sections((GENERATED / name / "equations.tex").read_text())["Base parameters"]
    kept, rows = [], []
    for lhs, rhs in lines:
        stem, link = re.fullmatch(r"\{?([A-Za-z]+(?:\^\{[+-]\})?)_\{(\d+)\}\}?(?:\^\{R\})?",
                                  lhs).groups()
        kept.append(parameter_index(stem, link))
        expr = parse_latex(_rename(rhs))
        row = np.zeros(PARAMETERS_PER_LINK * robot.n)
        for symbol in expr.free_symbols:  # beta_i is linear in the parameters
            row[int(re.fullmatch(r"p_\{(\d+)\}", symbol.name).group(1))] = float(expr.diff(symbol))
        rows.append(row)
    regrouping = np.array(rows)  # beta = regrouping @ pi
    runtime = base_parameters(robot)
    assert kept == list(runtime.independent)
    rng = np.random.default_rng(11)
    q = robot.random_q(50, rng)
    qd, qdd = rng.uniform(-1, 1, (2,) + q.shape)
    Y = robot.regressor(q, qd, qdd)
    for _ in range(5):
        pi = rng.uniform(-1, 1, PARAMETERS_PER_LINK * robot.n)
        tau = Y @ pi
        beta = regrouping @ pi
        np.testing.assert_allclose(Y[..., kept] @ beta, tau, rtol=0,
                                   atol=1e-8 * np.abs(tau).max())
        np.testing.assert_allclose(beta, runtime.project(pi), rtol=0, atol=1e-8)
