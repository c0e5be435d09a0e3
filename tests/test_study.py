"""The whole study in its quick size: every file is written and valid, the numbers are sane; the CLI."""

import io
import re
from pathlib import Path

import numpy as np
import pytest

import matplotlib  # noqa: F401  (the test extra has it: a missing one fails, never skips)

from kr16_models.generator import cli
from kr16_models import plots, study
from kr16_models.progress import Progress

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
GIF_MAGICS = (b"GIF87a", b"GIF89a")


#: Labels of each study figure found outside its canvas (clipped), by file name.
CLIPPED = {}


def labels_outside(figure) -> list:
    """Axis labels and titles of ``figure`` that do not lie wholly inside its canvas."""
    figure.canvas.draw()
    renderer, box = figure.canvas.get_renderer(), figure.bbox
    texts = [figure._suptitle] if figure._suptitle is not None else []
    for ax in figure.axes:
        texts += [ax.xaxis.label, ax.yaxis.label, ax.title]
        texts += [ax.zaxis.label] if hasattr(ax, "zaxis") else []
    outside = []
    for text in texts:
        if text.get_text() and text.get_visible():
            extent = text.get_window_extent(renderer)
            if (extent.x0 < box.x0 - 0.5 or extent.y0 < box.y0 - 0.5 or extent.x1 > box.x1 + 0.5
                    or extent.y1 > box.y1 + 0.5):
                outside.append(text.get_text())
    return outside


@pytest.fixture(scope="module")
def quick_study(tmp_path_factory, monkeypatch_module):
    monkeypatch_module.delenv("DISPLAY", raising=False)
    monkeypatch_module.delenv("WAYLAND_DISPLAY", raising=False)
    save = plots.save

    def checked_save(figure, path, dpi=110):
        CLIPPED[Path(path).name] = labels_outside(figure)
        return save(figure, path, dpi)

    monkeypatch_module.setattr(plots, "save", checked_save)
    stream = io.StringIO()
    result = study.run_study("kr16", tmp_path_factory.mktemp("study"), quick=True,
                             progress=Progress("kr16", stream=stream))
    result.progress_text = stream.getvalue()
    return result


@pytest.fixture(scope="module")
def monkeypatch_module():
    with pytest.MonkeyPatch.context() as patch:
        yield patch


def test_every_file_is_written_and_valid(quick_study):
    files = [Path(f) for f in quick_study.files]
    suffixes = {f.suffix for f in files}
    assert suffixes == {".png", ".gif", ".md"}
    assert sum(f.suffix == ".png" for f in files) >= 20
    for f in files:
        data = f.read_bytes()
        if f.suffix == ".png":
            assert data[:8] == PNG_MAGIC and len(data) > 10_000, f
        elif f.suffix == ".gif":
            assert data[:6] in GIF_MAGICS and len(data) > 10_000, f
    report = (quick_study.folder / "report.md").read_text()
    for heading in ("## Trajectories", "## Workspace", "## Control", "## Timing"):
        assert heading in report
    assert "no data-sheet figure found" in report  # the KR 16-2: none was found


def test_numbers_behind_the_figures(quick_study):
    n = quick_study.numbers
    assert n["reach"] <= n["reach_bound"] + 1e-12
    assert 13.0 < n["volume_extrapolated"] < 16.0 and n["volume_error"] < 1.0  # 20 mm cells
    assert n["manipulability_home"] == pytest.approx(0.0, abs=1e-9)  # home is wrist-singular
    assert n["energy_drift"] < 1e-3
    assert n["computed torque | exact model"] < 1e-3  # mm
    assert n["PD + gravity | 16 kg payload not in the model"] > n["computed torque | 16 kg payload not in the model"]
    assert n["singular_line_events"] >= 1 and n["line_events"] == 0
    assert np.isfinite(quick_study.timings["total"])


def test_every_section_reports_its_start_and_end(quick_study):
    """One line as a section starts and one as it ends with its time (or the two on one line
    when nothing came between), in the order of the report; no bar off a terminal."""
    text = quick_study.progress_text
    report = (quick_study.folder / "report.md").read_text()
    sections = [line[3:] for line in report.splitlines()
                if line.startswith("## ") and line != "## Timing"]
    assert len(sections) >= 8
    for title in sections:
        start, end = f"[kr16] {title} ...", re.compile(rf"\[kr16\] {re.escape(title)}(:| \.\.\.) "
                                                       r"(\d+\.\d) s$", re.M)
        assert start in text, title
        assert end.search(text), title
    positions = [text.index(f"[kr16] {title} ...") for title in sections]
    assert positions == sorted(positions)
    assert "\r" not in text  # no bar drawn into a log


def test_no_figure_label_is_clipped(quick_study):
    assert CLIPPED and all(f.endswith(".png") for f in CLIPPED)
    assert {name: labels for name, labels in CLIPPED.items() if labels} == {}


def test_cli_study_command(monkeypatch, tmp_path):
    calls = []

    def run_study(robot, folder, progress=None):
        calls.append((robot, folder))
        return study.StudyResult(Path(folder), [str(tmp_path / "report.md")],
                                 timings={"total": 1.0})

    monkeypatch.setattr(study, "run_study", run_study)
    assert cli.main(["study", "kr16_arc_hw", "--output", str(tmp_path), "--quiet"]) == 0
    assert cli.main(["study"]) == 0
    assert calls == [("kr16_arc_hw", tmp_path), ("kr16", Path("study-kr16"))]
