"""The documentation builds offline with Sphinx, every warning an error."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_sphinx_site_builds_without_warnings(tmp_path):
    environment = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html",
         "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"), str(tmp_path / "html")],
        capture_output=True, text=True, timeout=900, env=environment, cwd=ROOT)
    assert result.returncode == 0, (result.stdout + result.stderr)[-5000:]
    html = tmp_path / "html"
    for page in ("index.html", "description-format.html", "api/robot.html",
                 "api/kernels.html", "tutorials/kr16-in-ten-minutes.html"):
        assert (html / page).is_file(), page
    # The API reference is read from the docstrings: a method and a compiled kernel appear.
    assert "jacob0" in (html / "api" / "robot.html").read_text()
    assert "Parameters" in (html / "api" / "kernels.html").read_text()
