"""The command line as a person meets it: every user error is one line on stderr and exit
status 2, before any work; --version; what check compares against; the progress lines."""

from __future__ import annotations

import io
import re
import sys
import tomllib
from pathlib import Path

import pytest

from kr16_models.generator import cli
from kr16_models.generator import description as descriptions
from kr16_models.progress import Progress
from kr16_models.robot import available

ROOT = Path(__file__).resolve().parents[1]


def run(capsys, *argv):
    """main(argv): (exit status, stdout, stderr)."""
    status = cli.main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def assert_one_line_error(status, err):
    assert status == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err


@pytest.mark.parametrize("argv", [["generate", "nosuch"], ["check", "nosuch"],
                                  ["latex", "nosuch", "M[1,1]"], ["export", "nosuch"]])
def test_unknown_description_lists_the_shipped_robots(capsys, argv):
    status, out, err = run(capsys, *argv)
    assert_one_line_error(status, err)
    assert "unknown robot 'nosuch'" in err and out == ""
    for name in descriptions.shipped():
        assert name in err


@pytest.mark.parametrize("argv", [["verify", "nosuch"], ["study", "nosuch"]])
def test_unknown_compiled_robot_lists_the_built_robots(capsys, argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    status, out, err = run(capsys, *argv)
    assert_one_line_error(status, err)
    assert "unknown robot 'nosuch'" in err
    for name in available():
        assert name in err
    assert list(tmp_path.iterdir()) == []  # no study folder made


@pytest.mark.parametrize("argv", [
    ["generate", "kr16", "--output", "/dev/null/x"],
    ["export", "kr16", "--output", "/dev/null/x"],
    ["export", "kr16", "--generated", "/dev/null/x"],
    ["study", "--output", "/dev/null/x"]])
def test_unwritable_output(capsys, argv):
    status, out, err = run(capsys, *argv)
    assert_one_line_error(status, err)
    assert "/dev/null/x" in err and "/dev/null is not a folder" in err
    assert "deriving" not in err  # failed before any work


@pytest.mark.parametrize("argv, option", [
    (["verify", "--states", "0"], "--states"), (["verify", "--states", "-5"], "--states"),
    (["verify", "--states", "many"], "--states"), (["verify", "--seed", "-1"], "--seed"),
    (["generate", "--jobs", "0"], "--jobs"), (["check", "--jobs", "-2"], "--jobs")])
def test_counts_must_be_positive(capsys, argv, option):
    status, _, err = run(capsys, *argv)
    assert_one_line_error(status, err)
    assert err.startswith(f"error: {option}: expected")


@pytest.mark.parametrize("argv", [[], ["nosuch"], ["verify", "--nosuch"],
                                  ["latex", "kr16"]])
def test_argparse_errors_are_one_line(capsys, argv):
    status, _, err = run(capsys, *argv)
    assert_one_line_error(status, err)
    assert "--help" in err


def test_a_missing_description_file(capsys, tmp_path):
    status, _, err = run(capsys, "generate", str(tmp_path / "arm.toml"))
    assert_one_line_error(status, err)
    assert str(tmp_path / "arm.toml") in err


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["--version"])
    out = capsys.readouterr().out
    assert exit_.value.code == 0
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert re.fullmatch(rf"kr16-models {re.escape(version)} \(sympy [\d.]+, numpy [\d.]+\)\n", out)


def test_check_says_what_it_compares_against(capsys, tmp_path, monkeypatch):
    """Outside a source tree check compares with ./generated: where there is none, it says so
    (and what to do) instead of reporting every robot out of date."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli, "_in_source_tree", lambda: False)
    status, out, err = run(capsys, "check", "kr16", "--quiet")
    assert_one_line_error(status, err)
    assert f"{tmp_path / 'generated'} is not a folder" in err
    assert "not run from a source tree" in err and "--output" in err and out == ""


def test_missing_matplotlib_is_found_before_any_work(capsys, tmp_path, monkeypatch):
    from kr16_models import study

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib fails
    folder = tmp_path / "study"
    status, out, err = run(capsys, "study", "--output", str(folder))
    assert_one_line_error(status, err)
    assert "matplotlib" in err and "pip install 'kr16-models[plot]'" in err
    assert not folder.exists() and out == ""
    with pytest.raises(ImportError, match=r"kr16-models\[plot\]"):
        study.run_study("kr16", folder)
    assert not folder.exists()


# Progress --------------------------------------------------------------------------------
class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_step_is_one_line_when_nothing_comes_between():
    stream = io.StringIO()
    progress = Progress("kr16", stream=stream)
    with progress.step("deriving"):
        pass
    assert re.fullmatch(r"\[kr16\] deriving \.\.\. \d+\.\d s\n", stream.getvalue())


def test_a_step_with_output_inside_ends_on_its_own_line():
    stream = io.StringIO()
    progress = Progress("kr16", stream=stream)
    progress.begin("Control")
    progress.message("12 runs")
    seconds = progress.end("Control")
    assert seconds >= 0
    lines = stream.getvalue().splitlines()
    assert lines[0] == "[kr16] Control ..." and lines[1] == "[kr16] 12 runs"
    assert re.fullmatch(r"\[kr16\] Control: \d+\.\d s", lines[2])


def test_whole_lines_and_disabled():
    stream = io.StringIO()
    with Progress("arm", stream=stream, whole_lines=True).step("optimising rne"):
        pass
    assert re.fullmatch(r"\[arm\] optimising rne: \d+\.\d s\n", stream.getvalue())
    quiet = io.StringIO()
    progress = Progress("arm", enabled=False, stream=quiet)
    with progress.step("x"):
        assert list(progress.iterate(range(5), "loop")) == [0, 1, 2, 3, 4]
    assert quiet.getvalue() == ""


def test_a_failing_step_closes_its_line():
    stream = io.StringIO()
    with pytest.raises(RuntimeError):
        with Progress("kr16", stream=stream).step("Workspace"):
            raise RuntimeError("boom")
    assert stream.getvalue() == "[kr16] Workspace ...\n"


def test_bars_only_on_a_terminal():
    import tqdm  # noqa: F401  (the test extra has it; a missing one fails, never skips)
    log = io.StringIO()
    progress = Progress("kr16", stream=log)
    assert not progress.draws_bars
    assert list(progress.iterate(range(3), "runs")) == [0, 1, 2]
    assert log.getvalue() == ""
    terminal = Terminal()
    progress = Progress("kr16", stream=terminal)
    assert progress.draws_bars
    assert list(progress.iterate(range(3), "runs")) == [0, 1, 2]
    assert "[kr16] runs" in terminal.getvalue() and "0/3" in terminal.getvalue()
