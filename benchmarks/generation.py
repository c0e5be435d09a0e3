"""Time the generator on arms written as users write them.

Run from the repository root::

    .venv/bin/python benchmarks/generation.py [--arms ur5,ur5_numeric,panda,panda_numeric]

Each arm is generated in full (every kernel, its specialised variant, the LaTeX and the
manifest, nothing written) and the time is printed beside its target: 90 s for a six-joint arm
and 180 s for a seven-joint arm on the reference machine, with angles written as floats that
snap to multiples of 15 degrees (roboticstoolbox's ``1.5707963267948966``) or that are truly
numeric (twists off by a few degrees). Wall time and the process's CPU time are both printed:
on a shared machine the CPU time is the figure to compare. See ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from kr16_models.generator.description import load  # noqa: E402
from kr16_models.generator.pipeline import generate  # noqa: E402

DATA = ROOT / "tests" / "data"
#: Seconds allowed per arm, by number of joints.
TARGET_SECONDS = {6: 90.0, 7: 180.0}
#: Twists of the numeric variants: each written twist of +-pi/2 replaced by a value a few
#: degrees away, which no rule snaps.
NUMERIC_TWISTS = {"1.5707963267948966": "1.52", "-1.5707963267948966": "-1.62"}


def numeric_variant(path: Path, folder: Path) -> Path:
    """A copy of a description whose +-pi/2 twists are numeric (see NUMERIC_TWISTS)."""
    text = path.read_text(encoding="utf-8")
    for written, numeric in NUMERIC_TWISTS.items():
        text = re.sub(rf"^alpha = {re.escape(written)}$", f"alpha = {numeric}", text, flags=re.M)
    name = re.search(r'^name = "(\w+)"', text, flags=re.M).group(1)
    text = text.replace(f'name = "{name}"', f'name = "{name}_numeric"', 1)
    copy = folder / f"{name}_numeric.toml"
    copy.write_text(text, encoding="utf-8")
    return copy


#: The joint and the link that put the Panda on a horizontal linear rail: the 8-joint arm of
#: the size guard (generator/description.py MAX_JOINTS), measured here rather than assumed.
RAIL_JOINT = """[[joints]]
name = "rail"
type = "prismatic"
a = 0.0
alpha = 0.0
d = 0.0
theta = 0
sign = 1
range_m = [0.0, 2.0]

"""
RAIL_LINK = """[[links]]
XX = 0.2
XY = 0.0
XZ = 0.0
YY = 0.2
YZ = 0.0
ZZ = 0.3
MX = 0.0
MY = 0.0
MZ = 0.5
M = 10.0
Ia = 0.0
gear_ratio = 1.0
Fc = 0.0
Fv = 0.0

"""


def rail_variant(path: Path, folder: Path) -> Path:
    """The Panda carried by a prismatic rail (8 joints): the rail along z0, the Panda's first
    axis turned to the horizontal (alpha = -pi/2) on the carriage."""
    text = path.read_text(encoding="utf-8")
    head, joints = text.split("[[joints]]", 1)
    joints = "[[joints]]" + joints
    joints = joints.replace('alpha = 0.0\n', 'alpha = "-pi/2"\n', 1)
    links = joints.index("[[links]]")
    text = head + RAIL_JOINT + joints[:links] + RAIL_LINK + joints[links:]
    name = re.search(r'^name = "(\w+)"', text, flags=re.M).group(1)
    text = text.replace(f'name = "{name}"', f'name = "{name}_rail"', 1)
    copy = folder / f"{name}_rail.toml"
    copy.write_text(text, encoding="utf-8")
    return copy


def arms(folder: Path) -> dict:
    return {
        "ur5": DATA / "ur5_rtb.toml",
        "ur5_numeric": numeric_variant(DATA / "ur5_rtb.toml", folder),
        "panda": DATA / "panda_mdh.toml",
        "panda_numeric": numeric_variant(DATA / "panda_mdh.toml", folder),
        "panda_rail": rail_variant(DATA / "panda_mdh.toml", folder),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--arms", default="ur5,ur5_numeric,panda,panda_numeric,panda_rail",
                        help="comma-separated: ur5, ur5_numeric, panda, panda_numeric, "
                             "panda_rail (8 joints)")
    args = parser.parse_args(argv)
    print(f"{'arm':<16} {'joints':>6} {'snapped':>7} {'wall (s)':>9} {'CPU (s)':>8} "
          f"{'target (s)':>10} {'CPU / target':>12}")
    with tempfile.TemporaryDirectory() as folder:
        paths = arms(Path(folder))
        for name in args.arms.split(","):
            description = load(paths[name])
            wall, cpu = time.perf_counter(), time.process_time()
            generate(description)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            target = TARGET_SECONDS.get(description.n, float("nan"))
            print(f"{name:<16} {description.n:>6} {len(description.snapped):>7} {wall:>9.1f} "
                  f"{cpu:>8.1f} {target:>10.0f} {cpu / target:>12.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
