"""The description loader: every kind of error names the file, the field and the bad value.

Each error case writes a modified copy of the shipped ``kr16.toml`` to ``tmp_path`` (read with
tomllib, edited as data, written back with the tiny TOML writer below; invalid TOML is written as
text) and checks the :class:`DescriptionError` raised by :func:`kr16_models.generator.description.load`.
"""

import copy
import hashlib
import json
import math
import tomllib
from pathlib import Path

import pytest
import sympy as sp

from kr16_models.generator.description import DESCRIPTIONS_DIR, DescriptionError, load, shipped

ROOT = Path(__file__).resolve().parent.parent
KR16 = DESCRIPTIONS_DIR / "kr16.toml"


# A tiny TOML writer (enough for the descriptions: scalars, arrays, tables, arrays of tables).
def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # 'nan', 'inf', '-inf' are TOML literals too
    if isinstance(value, str):
        return json.dumps(value)  # a valid TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _is_table_array(value) -> bool:
    return isinstance(value, list) and value and all(isinstance(v, dict) for v in value)


def _table(lines, data, prefix):
    for key, value in data.items():
        if not isinstance(value, dict) and not _is_table_array(value):
            lines.append(f"{key} = {_value(value)}")
    for key, value in data.items():
        if isinstance(value, dict):
            lines.append(f"\n[{prefix}{key}]")
            _table(lines, value, f"{prefix}{key}.")
    for key, value in data.items():
        if _is_table_array(value):
            for entry in value:
                lines.append(f"\n[[{prefix}{key}]]")
                _table(lines, entry, f"{prefix}{key}.")


def dumps(data: dict) -> str:
    lines = []
    _table(lines, data, "")
    return "\n".join(lines) + "\n"


def kr16_data() -> dict:
    return tomllib.loads(KR16.read_text(encoding="utf-8"))


def write(tmp_path, data, name="robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(dumps(data) if isinstance(data, dict) else data, encoding="utf-8")
    return path


def load_error(path) -> DescriptionError:
    with pytest.raises(DescriptionError) as info:
        load(path)
    return info.value


def assert_names(error, path, field, *shown):
    """The message names the file, the field and (each of) the bad value(s)."""
    message = str(error)
    assert str(path) in message, message
    assert f": {field}:" in message, f"field {field!r} not named: {message}"
    assert error.field == field, message
    for text in shown:
        assert str(text) in message, f"{text!r} not in {message}"


def edited(tmp_path, edit):
    data = kr16_data()
    edit(data)
    return write(tmp_path, data)


# Sanity of the helper ------------------------------------------------------------------------
def test_writer_round_trips_the_kr16(tmp_path):
    """The unmodified copy loads to the same robot (only path and hash differ)."""
    original = load(KR16)
    copy_ = load(write(tmp_path, kr16_data()))
    for field in ("name", "title", "convention", "gravity", "base", "tool", "joints", "links",
                  "sources"):
        assert getattr(copy_, field) == getattr(original, field), field


# One test per kind of error ------------------------------------------------------------------
def test_missing_field(tmp_path):
    path = edited(tmp_path, lambda d: d["joints"][0].pop("a"))
    error = load_error(path)
    assert_names(error, path, "joints[0].a", "missing field")


@pytest.mark.parametrize("links", [5, 7])
def test_wrong_count_of_links(tmp_path, links):
    def edit(d):
        d["links"] = (d["links"] + [copy.deepcopy(d["links"][-1])])[:links]
    path = edited(tmp_path, edit)
    error = load_error(path)
    assert_names(error, path, "links", f"(got {links})", "(6)")


def test_not_a_number(tmp_path):
    path = edited(tmp_path, lambda d: d["joints"][1].update(a="abc"))
    error = load_error(path)
    assert_names(error, path, "joints[1].a", "must be a number", "'abc'")


def test_unknown_convention(tmp_path):
    path = edited(tmp_path, lambda d: d.update(convention="denavit"))
    error = load_error(path)
    assert_names(error, path, "convention", "'denavit'", "standard", "modified")


def test_limit_min_greater_than_max(tmp_path):
    path = edited(tmp_path, lambda d: d["joints"][2].update(range_deg=[154.0, -130.0]))
    error = load_error(path)
    assert_names(error, path, "joints[2].range_deg", "154.0", "-130.0")


def test_negative_mass(tmp_path):
    path = edited(tmp_path, lambda d: d["links"][1].update(M=-30.49))
    error = load_error(path)
    assert_names(error, path, "links[1].M", "-30.49")


def test_inertia_not_positive_definite(tmp_path):
    # Link 6: XX about the centre of mass = XX - MZ^2 / M < 0.
    path = edited(tmp_path, lambda d: d["links"][5].update(XX=0.0005))
    error = load_error(path)
    assert_names(error, path, "links[5]", "not positive semi-definite", "principal moments")


def test_inertia_violates_triangle_inequality(tmp_path):
    # Link 6: ZZ about the centre of mass 0.005 > XX_G + YY_G ~ 0.0019, still positive definite.
    path = edited(tmp_path, lambda d: d["links"][5].update(ZZ=0.005))
    error = load_error(path)
    assert_names(error, path, "links[5]", "triangle inequality", "principal moments")


# Coulomb friction: one Fc, or Fc_pos and Fc_neg ------------------------------------------------
def test_one_coulomb_value_means_both_directions():
    link = load(KR16).links[3]
    assert link.Fc_pos == link.Fc_neg == kr16_data()["links"][3]["Fc"] > 0


def test_coulomb_friction_per_direction(tmp_path):
    def edit(d):
        link = d["links"][2]
        del link["Fc"]
        link.update(Fc_pos=12.5, Fc_neg=19.0)
    link = load(edited(tmp_path, edit)).links[2]
    assert (link.Fc_pos, link.Fc_neg) == (12.5, 19.0)


@pytest.mark.parametrize("given, named", [("Fc_pos", "Fc_neg"), ("Fc_neg", "Fc_pos")])
def test_one_direction_alone_is_refused(tmp_path, given, named):
    def edit(d):
        del d["links"][4]["Fc"]
        d["links"][4][given] = 3.0
    path = edited(tmp_path, edit)
    error = load_error(path)
    assert_names(error, path, f"links[4].{named}", "missing field", f"{given} is given",
                 "Fc for both")


@pytest.mark.parametrize("extra", ["Fc_pos", "Fc_neg"])
def test_fc_beside_a_direction_is_refused(tmp_path, extra):
    path = edited(tmp_path, lambda d: d["links"][1].update({extra: 4.0}))
    error = load_error(path)
    assert_names(error, path, f"links[1].{extra}", "either Fc", "not Fc and " + extra, "4.0")


def test_no_coulomb_field_is_refused(tmp_path):
    path = edited(tmp_path, lambda d: d["links"][0].pop("Fc"))
    error = load_error(path)
    assert_names(error, path, "links[0].Fc", "missing field", "Fc_pos and Fc_neg")


@pytest.mark.parametrize("field, value", [("Fc", -1.0), ("Fc_neg", -0.25)])
def test_negative_coulomb_friction(tmp_path, field, value):
    def edit(d):
        if field != "Fc":
            d["links"][5].pop("Fc")
            d["links"][5].update(Fc_pos=1.0)
        d["links"][5][field] = value
    path = edited(tmp_path, edit)
    error = load_error(path)
    assert_names(error, path, f"links[5].{field}", "must be >= 0", str(value))


@pytest.mark.parametrize("sign", [0, 2, True, "1"])
def test_bad_sign(tmp_path, sign):
    path = edited(tmp_path, lambda d: d["joints"][3].update(sign=sign))
    error = load_error(path)
    assert_names(error, path, "joints[3].sign", "1 or -1", repr(sign))


@pytest.mark.parametrize("angle", ["pi/x", "pie", "2pi", "pi/2.5", "pi/0"])
def test_bad_angle_string(tmp_path, angle):
    """"pi/0" matches the pi-multiple pattern and becomes SymPy's zoo (complex infinity) unless
    rejected: it must be an error like any other bad angle."""
    path = edited(tmp_path, lambda d: d["joints"][0].update(alpha=angle))
    try:
        description = load(path)
    except DescriptionError as error:
        assert_names(error, path, "joints[0].alpha", repr(angle))
    else:
        pytest.fail(f"alpha = {angle!r} was accepted as {description.joints[0].alpha!r}")


@pytest.mark.parametrize("where, key", [("top", "colour"), ("joints", "range_rad"),
                                        ("links", "mass"), ("tool", "rpy")])
def test_unknown_field(tmp_path, where, key):
    def edit(d):
        table = {"top": d, "joints": d["joints"][4], "links": d["links"][2],
                 "tool": d["tool"]}[where]
        table[key] = [1.0, 2.0]
    path = edited(tmp_path, edit)
    field = {"top": key, "joints": f"joints[4].{key}", "links": f"links[2].{key}",
             "tool": f"tool.{key}"}[where]
    error = load_error(path)
    assert_names(error, path, field, "unknown field", "[1.0, 2.0]")


def test_invalid_toml(tmp_path):
    text = KR16.read_text(encoding="utf-8").replace('name = "A3"', 'name = "A3', 1)
    path = write(tmp_path, text)
    error = load_error(path)
    assert_names(error, path, "(file)", "not valid TOML", "line")


def test_not_utf8(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_bytes(KR16.read_bytes().replace(b"KUKA KR 16-2\"", b"KUKA \xff\"", 1))
    error = load_error(path)
    assert_names(error, path, "(file)", "not valid TOML")


def test_missing_file(tmp_path):
    path = tmp_path / "absent.toml"
    error = load_error(path)
    assert_names(error, path, "(file)", "cannot be read")


def test_unknown_shipped_name():
    error = load_error("no_such_robot")
    assert "no_such_robot" in str(error) and "cannot be read" in str(error)


def test_duplicate_joint_name(tmp_path):
    path = edited(tmp_path, lambda d: d["joints"][4].update(name="A2"))
    error = load_error(path)
    assert_names(error, path, "joints[4].name", "duplicate", "'A2'")


def test_endless_joint_with_a_range(tmp_path):
    path = edited(tmp_path, lambda d: d["joints"][5].update(endless=True))
    error = load_error(path)
    assert_names(error, path, "joints[5].range_deg", "endless", "[-350.0, 350.0]")


def test_endless_joint_without_range_loads(tmp_path):
    def edit(d):
        d["joints"][5]["endless"] = True
        del d["joints"][5]["range_deg"]
    joint = load(edited(tmp_path, edit)).joints[5]
    assert joint.q_min is None and joint.q_max is None


@pytest.mark.parametrize("speed", [0, 0.0, -156.0])
def test_non_positive_max_speed(tmp_path, speed):
    path = edited(tmp_path, lambda d: d["joints"][1].update(max_speed_deg_s=speed))
    error = load_error(path)
    assert_names(error, path, "joints[1].max_speed_deg_s", "positive", f"(got {speed!r})")


def test_non_positive_max_accel(tmp_path):
    path = edited(tmp_path, lambda d: d["joints"][0].update(max_accel_deg_s2=0))
    error = load_error(path)
    assert_names(error, path, "joints[0].max_accel_deg_s2", "positive", "(got 0)")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("field", ["joints[1].a", "joints[3].d", "joints[2].theta",
                                   "links[2].M", "links[0].XX", "links[4].Fv",
                                   "joints[0].max_speed_deg_s", "joints[0].range_deg",
                                   "gravity", "base.xyz", "tool.rpy_deg"])
def test_nan_and_inf(tmp_path, field, value):
    def edit(d):
        if field.startswith(("joints", "links")):
            head, key = field.split(".")
            table = d[head.split("[")[0]][int(head[head.index("[") + 1:-1])]
        elif "." in field:
            head, key = field.split(".")
            table = d[head]
        else:
            table, key = d, field
        if isinstance(table[key], list):
            table[key] = [value] + table[key][1:]
        else:
            table[key] = value
    path = edited(tmp_path, edit)
    assert ("nan" if math.isnan(value) else "inf") in path.read_text()  # TOML literals
    error = load_error(path)
    assert_names(error, path, field, "finite", repr(value))


def test_first_error_wins_and_nothing_partial_is_returned(tmp_path):
    """Two errors: the first in file order is reported (joints before links)."""
    def edit(d):
        d["joints"][1]["a"] = "abc"
        d["links"][0]["M"] = -1.0
    error = load_error(edited(tmp_path, edit))
    assert error.field == "joints[1].a"


# Shipped descriptions ------------------------------------------------------------------------
@pytest.mark.parametrize("name", shipped())
def test_shipped_description_loads_and_hash_matches(name):
    path = DESCRIPTIONS_DIR / f"{name}.toml"
    description = load(name)
    assert description.name == name
    assert Path(description.path).resolve() == path.resolve()
    assert description.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert len(description.links) == len(description.joints) == description.n
    for joint in description.joints:
        for value in (joint.a, joint.alpha, joint.d, joint.theta):
            assert value.is_finite and value.is_real, (joint.name, value)
    # A path to the same file gives the same description.
    assert load(path).sha256 == description.sha256


@pytest.mark.parametrize("name", shipped())
def test_committed_manifest_records_the_description_hash(name):
    manifest = ROOT / "generated" / name / "manifest.json"
    if not manifest.is_file():
        pytest.fail(f"{manifest} missing: run `kr16-models generate {name}`")
    recorded = json.loads(manifest.read_text())["description"]
    assert recorded == {"file": f"{name}.toml", "sha256": load(name).sha256}


def test_shipped_lists_every_toml():
    assert shipped() == sorted(p.stem for p in DESCRIPTIONS_DIR.glob("*.toml"))
    assert "kr16" in shipped()


def test_pi_multiples_are_exact():
    joints = load("kr16").joints
    assert joints[0].alpha == -sp.pi / 2
    assert joints[2].theta == sp.pi / 2
    assert joints[1].a == sp.Float("0.68", 17)
