"""Sphinx configuration of the kr16-models documentation.

Built offline (no intersphinx, no remote assets at build time) with warnings as errors by
tests/test_docs.py: ``sphinx-build -W -b html docs <out>``. The API reference is read from the
numpydoc docstrings of the installed package and of the compiled kernel modules.
"""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "kr16-models"
author = "kr16-models contributors"
copyright = "kr16-models contributors"

import kr16_models  # noqa: E402

release = version = kr16_models.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build"]
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# numpydoc renders the Parameters/Returns sections; no per-member autosummary stubs are
# generated, so that the build writes nothing into the source tree.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False}
# The study and plots import matplotlib lazily; nothing is mocked: the docs extra and the
# test extra both install what autodoc imports.

html_theme = "alabaster"
html_static_path = []
html_title = f"kr16-models {release}"

# A module's docstring lists its references once; its functions cite them as ``[1]_``
# without a References section of their own, which numpydoc would report as unknown
# targets. Unreferenced entries of a References section are harmless.
suppress_warnings = ["ref.citation"]

import re  # noqa: E402

_CITATION = re.compile(r"\[(\d+)\]_")
_LITERAL = re.compile(r"(``.*?``|`[^`]*`)")


def _plain_text_formulas(app, what, name, obj, options, lines):
    """Docstrings write formulas as plain text (``|qd|``, ``|e_i(t)| <= ...``): a bar outside
    literals and math is a character, not an RST substitution; a citation of the module's
    references in a docstring without its own References section is plain text."""
    has_references = any(line.strip() == "References" for line in lines)
    math_indent = None
    for k, line in enumerate(lines):
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if math_indent is not None:
            if stripped and indent <= math_indent:
                math_indent = None
            else:
                continue
        if stripped.startswith(".. math::"):
            math_indent = indent
            continue
        parts = _LITERAL.split(line)
        for p in range(0, len(parts), 2):
            parts[p] = parts[p].replace("|", "\\|")
            if not has_references:
                parts[p] = _CITATION.sub(r"[\1]", parts[p])
        lines[k] = "".join(parts)


def setup(app):
    # Before numpydoc (priority 500) turns the sections into RST.
    app.connect("autodoc-process-docstring", _plain_text_formulas, priority=400)
