"""The symbols of the models, 1-based as in the textbooks (q1..qn), and their array layout.

Each kernel input is a flat C array; this module decides, once, which symbol sits at which
index, so that the derivation, the emitters, the manifest and the LaTeX agree.
"""

from __future__ import annotations

import sympy as sp

# The one definition of the layout: column names and the stems of their symbols.
from kr16_models.model import (PARAMETER_NAMES, PARAMETER_SYMBOLS,  # noqa: F401
                               PARAMETERS_PER_LINK)


def joint_symbols(prefix: str, n: int) -> tuple:
    """``q1..qn`` (or ``qd1..``, ``qdd1..``): real scalars, 1-based names."""
    return tuple(sp.Symbol(f"{prefix}{i}", real=True) for i in range(1, n + 1))


def matrix_symbols(prefix: str, rows: int = 3, cols: int = 4) -> sp.Matrix:
    """A matrix of symbols ``<prefix>11 .. <prefix><rows><cols>``, completed to a 4x4
    homogeneous transform when ``rows, cols == 3, 4``."""
    entries = [[sp.Symbol(f"{prefix}{r + 1}{c + 1}", real=True) for c in range(cols)]
               for r in range(rows)]
    matrix = sp.Matrix(entries)
    if (rows, cols) == (3, 4):
        matrix = matrix.col_join(sp.Matrix([[0, 0, 0, 1]]))
    return matrix


def parameter_symbols(n: int) -> tuple:
    """Per link ``XX1, XY1, ... Ia1, Fcp1, Fcn1, Fv1, XX2, ...``: the layout of the parameter
    vector (``Fcp``, ``Fcn``: the Coulomb friction ``Fc_pos``, ``Fc_neg``)."""
    return tuple(sp.Symbol(f"{stem}{j}", real=True)
                 for j in range(1, n + 1) for stem in PARAMETER_SYMBOLS)


class Symbols:
    """All the symbols of an n-joint arm."""

    def __init__(self, n: int):
        self.n = n
        self.q = joint_symbols("q", n)
        self.qd = joint_symbols("qd", n)
        self.qdd = joint_symbols("qdd", n)
        self.base = matrix_symbols("base")
        self.tool = matrix_symbols("tool")
        self.parameters = parameter_symbols(n)
        self.gravity = tuple(sp.Symbol(f"g{axis}", real=True) for axis in "xyz")

    def link_parameters(self, j: int) -> dict:
        """The parameter symbols of link ``j`` (1-based), by name (:data:`PARAMETER_NAMES`)."""
        k = len(PARAMETER_NAMES)
        return dict(zip(PARAMETER_NAMES, self.parameters[(j - 1) * k:j * k]))


def transform_entries(matrix: sp.Matrix) -> tuple:
    """The 12 free entries of a homogeneous transform, row-major (the kernel input layout of
    ``base`` and ``tool``: the caller passes the full 4x4, row-major; the last row is unused)."""
    return tuple(matrix[r, c] for r in range(4) for c in range(4))
