"""Strings from a description are data in every generated file, never code.

A small arm whose title, joint names, sources and file name hold every character sequence that
could end a literal or a comment of one of the emitted languages (Python/Cython docstrings and
comments, C comments, LaTeX) is generated, compiled and imported: importing runs nothing, the
C compiles, the LaTeX compiles, and every string reads back exactly from what was emitted. The
validation rules on names and labels are checked on their own.
"""

import importlib.util
import json
import re
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

from kr16_models.generator.description import DescriptionError, load, MAX_JOINTS
from kr16_models.generator.emit_latex import unescape
from kr16_models.generator.pipeline import generate
from kr16_models.generator.writer import write_robot
from kr16_models.naming import MAX_NAME_LENGTH, runtime_modules

ROOT = Path(__file__).resolve().parent.parent

#: Sequences that end or escape a literal or a comment in Python, C or LaTeX, and characters
#: outside ASCII. Each payload, if it ever became code, would leave a trace: a file named
#: MARKER (Python), a compile error (C), an error or the text INJECTED in the PDF (LaTeX).
PAYLOAD = ('"""; __import__("pathlib").Path(MARKER).touch(); """ \'\'\'; x = """ '
           '*/ #error INJECTED /* \\N{BULLET} \\x00 #include <stdio.h> '
           '\\input{INJECTED} \\def\\x{INJECTED} $ ^ _ & % # ~ { } < > | " '
           'é ñ Ω → 日本 😀')


def _toml(text: str) -> str:
    """A TOML basic string holding ``text`` (JSON's escapes are TOML's; astral characters are
    written as they are, since TOML has no surrogate pairs)."""
    return json.dumps(text, ensure_ascii=False)


def _arm_toml(payload: str) -> str:
    """A 2R planar arm, every free string carrying ``payload``."""
    lines = ['name = "untrusted"', f"title = {_toml('Arm ' + payload)}",
             'convention = "standard"', "gravity = [0.0, -9.81, 0.0]", "",
             "[sources]", f"{_toml('key ' + payload)} = {_toml('line one' + chr(10) + payload)}",
             ""]
    for i in (1, 2):
        lines += ["[[joints]]", f"name = {_toml(f'j{i} ' + payload)}", 'type = "revolute"',
                  "a = 0.5", "alpha = 0", "d = 0", "theta = 0", "sign = 1",
                  "range_deg = [-170.0, 170.0]", "max_speed_deg_s = 90.0",
                  "max_accel_deg_s2 = 180.0", ""]
    for _ in (1, 2):
        lines += ["[[links]]", "XX = 0.01", "XY = 0.0", "XZ = 0.0", "YY = 0.1", "YZ = 0.0",
                  "ZZ = 0.1", "MX = 0.2", "MY = 0.0", "MZ = 0.0", "M = 1.0", "Ia = 0.0",
                  "gear_ratio = 1.0", "Fc = 0.0", "Fv = 0.0", ""]
    return "\n".join(lines)


#: A file name may hold anything but "/" and NUL; this one holds a newline and comment ends.
FILE_NAME = 'arm """\n*\\ #include \\N{x} é % $.toml'


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    """The arm's description, generated files written to a folder, and the marker path."""
    folder = tmp_path_factory.mktemp("untrusted")
    marker = folder / "MARKER-was-created"
    payload = PAYLOAD.replace("MARKER", repr(str(marker)))
    path = folder / FILE_NAME
    path.write_text(_arm_toml(payload), encoding="utf-8")
    description = load(path)
    files = generate(description)
    write_robot(folder / "generated" / "untrusted", files)
    return description, files, folder / "generated" / "untrusted", marker, payload


def test_strings_reach_the_description_unchanged(hostile):
    description, _, _, _, payload = hostile
    assert description.title == "Arm " + payload
    assert [j.name for j in description.joints] == [f"j1 {payload}", f"j2 {payload}"]
    assert dict(description.sources) == {f"key {payload}": "line one\n" + payload}


def test_banners_carry_the_file_name_as_a_literal(hostile):
    """The file name (with a newline) is one JSON literal inside one comment line per file."""
    _, files, _, _, _ = hostile
    for name, text in files.items():
        if name == "manifest.json":
            assert json.loads(text)["description"]["file"] == FILE_NAME
            continue
        line = next(line for line in text.splitlines() if "regenerate with" in line)
        literal = line.split(" from ", 1)[1]
        assert json.loads(literal) == FILE_NAME, name
        assert "*/" not in literal


def test_module_metadata_and_docstring_round_trip(hostile):
    """The .pyx's docstring and METADATA, evaluated as Python, give the strings back."""
    description, files, _, _, _ = hostile
    pyx = files["_untrusted.pyx"]
    tree = compile(pyx.split("\ncimport", 1)[0], "<pyx head>", "exec", flags=0, dont_inherit=True)
    namespace = {}
    exec(tree, namespace)  # the head only: directives, banner comments, docstring
    assert namespace["__doc__"] == (f"Compiled kernels of the {description.title} (generated; "
                                    "see METADATA).")
    metadata_line = next(line for line in pyx.splitlines() if line.startswith("METADATA = "))
    metadata = json.loads(eval(metadata_line.split(" = ", 1)[1]))
    assert metadata["title"] == description.title
    assert [j["name"] for j in metadata["joints"]] == [j.name for j in description.joints]
    assert metadata["sources"] == dict(description.sources)


def _build(folder: Path, build: Path) -> Path:
    """Compile the robot's folder into ``build`` as the top-level module ``_untrusted``."""
    script = textwrap.dedent(f"""
        import json, numpy
        from pathlib import Path
        from Cython.Build import cythonize
        from setuptools import Extension, setup
        folder = Path({str(folder)!r})
        manifest = json.loads((folder / "manifest.json").read_text())
        sources = [str(folder / manifest["extension"])] + [str(folder / s) for s in manifest["sources"]]
        extension = Extension("_untrusted", sources, include_dirs=[str(folder), numpy.get_include()],
                              extra_compile_args=["-std=c99", "-O0"])
        setup(script_args=["build_ext", "--inplace", "--build-temp", "tmp"],
              ext_modules=cythonize([extension], include_path=[{str(ROOT)!r}, str(folder)],
                                    build_dir="cython", compiler_directives={{"language_level": 3}}))
    """)
    result = subprocess.run([sys.executable, "-c", script], cwd=build, capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    return build / f"_untrusted{suffix}"


def test_generated_module_builds_and_importing_runs_nothing(hostile, tmp_path):
    description, _, folder, marker, _ = hostile
    library = _build(folder, tmp_path)
    spec = importlib.util.spec_from_file_location("_untrusted", library)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert not marker.exists(), "importing the generated module ran code from the description"
    assert json.loads(module.METADATA)["title"] == description.title
    assert module.__doc__.startswith(f"Compiled kernels of the {description.title}")
    # The kernels work: the planar 2R at q = 0 reaches x = 1.0.
    identity = [1.0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    assert module.fkine([0.0, 0.0], identity, identity)[0, 3] == pytest.approx(1.0)


def test_latex_round_trips_and_compiles(hostile, tmp_path):
    description, files, _, _, _ = hostile
    tex = files["equations.tex"]
    title = re.search(r"^\\title\{(.*): closed-form models\}$", tex, re.M).group(1)
    assert unescape(title) == description.title
    rows = [line for line in tex.splitlines() if line.endswith("\\\\") and " & revolute & " in line]
    assert [unescape(row.split(" & ", 1)[0]) for row in rows] == [j.name for j in description.joints]
    engine = shutil.which("pdflatex")
    if engine is None:
        pytest.fail("pdflatex is needed to check that the document compiles (.ci/run installs it)")
    (tmp_path / "equations.tex").write_text(tex, encoding="utf-8")
    result = subprocess.run([engine, "-interaction=nonstopmode", "-halt-on-error",
                             "-no-shell-escape", "equations.tex"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:]
    assert "INJECTED" not in (tmp_path / "equations.log").read_text(errors="replace")
    if shutil.which("pdftotext"):
        text = subprocess.run(["pdftotext", "equations.pdf", "-"], cwd=tmp_path,
                              capture_output=True, text=True).stdout
        assert "INJECTED" in text  # printed as text, from the title and the joint names


# Validation ----------------------------------------------------------------------------------
def _write(tmp_path, text, file_name="arm.toml") -> Path:
    path = tmp_path / file_name
    path.write_text(text, encoding="utf-8")
    return path


def _variant(**replace) -> str:
    text = _arm_toml("plain")
    for old, new in replace.items():
        text = text.replace(old, new, 1)
    return text


@pytest.mark.parametrize("char", ["\n", "\r", "\x00", "\x1b", "\u202e", "\u200b", "\u2028"])
@pytest.mark.parametrize("field", ["title", "joints[0].name"])
def test_single_line_fields_reject_control_characters(tmp_path, char, field):
    text = _arm_toml("plain")
    if field == "title":
        text = text.replace('title = "Arm plain"', f"title = {_toml('Arm' + char)}")
    else:
        text = text.replace('name = "j1 plain"', f"name = {_toml('j1' + char)}")
    with pytest.raises(DescriptionError, match=rf"{re.escape(field)}: must not hold the control "
                                               rf"or format character U\+{ord(char):04X}"):
        load(_write(tmp_path, text))


def test_sources_may_hold_newlines_but_no_other_control_character(tmp_path):
    assert "line one\nplain" in dict(load(_write(tmp_path, _arm_toml("plain"))).sources).values()
    text = _arm_toml("plain").replace('"line one\\nplain"', '"line one\\u001b[31m"')
    with pytest.raises(DescriptionError, match=r"sources\.key plain: must not hold .*U\+001B"):
        load(_write(tmp_path, text))


@pytest.mark.parametrize("module", sorted(m for m in runtime_modules() if m.startswith("_")
                                          and m[1:].isidentifier() and m[1].isalpha()))
def test_names_of_runtime_modules_are_reserved(tmp_path, module):
    """A robot named like one of the runtime's own modules (``_checks``, ``_integrate``) would
    replace it in the build: rejected before any derivation."""
    text = _arm_toml("plain").replace('name = "untrusted"', f'name = "{module[1:]}"')
    with pytest.raises(DescriptionError, match=rf"name: is taken: the runtime has a module named "
                                               rf"'{module}'"):
        load(_write(tmp_path, text))


@pytest.mark.parametrize("name, message", [
    ("math", r"is taken: math\.h would shadow the C header"),
    ("kernel_math", r"is taken: kernel_math\.h would shadow"),
    ("kr16_kernels", r"must not end in '_kernels'"),
    ("a" * (MAX_NAME_LENGTH + 1), rf"at most {MAX_NAME_LENGTH} characters"),
    ("Arm", r"lowercase identifier"),
    ("arm-1", r"lowercase identifier"),
])
def test_names_that_would_clash_or_overflow_are_rejected(tmp_path, name, message):
    text = _arm_toml("plain").replace('name = "untrusted"', f'name = "{name}"')
    with pytest.raises(DescriptionError, match=rf"name: .*{message}"):
        load(_write(tmp_path, text))


def test_longest_name_is_accepted(tmp_path):
    name = "a" * MAX_NAME_LENGTH
    text = _arm_toml("plain").replace('name = "untrusted"', f'name = "{name}"')
    assert load(_write(tmp_path, text)).name == name


def test_more_joints_than_supported_are_rejected(tmp_path):
    joint = _arm_toml("plain").split("[[joints]]")[1]
    link = "[[links]]" + _arm_toml("plain").split("[[links]]")[1]
    head = _arm_toml("plain").split("[[joints]]")[0]
    text = head + "".join("[[joints]]" + joint.replace("j1 plain", f"j{i}")
                          for i in range(MAX_JOINTS + 1)) + link * (MAX_JOINTS + 1)
    with pytest.raises(DescriptionError, match=rf"joints: .*at most {MAX_JOINTS} joints"):
        load(_write(tmp_path, text))
