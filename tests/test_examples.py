"""The Python examples in examples/ run as a user runs them and show what they claim."""

import os
import runpy
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def run_example(name: str) -> str:
    environment = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, str(EXAMPLES / name)], capture_output=True,
                            text=True, timeout=600, env=environment, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def test_every_python_example_is_tested():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == ["identification.py", "kr16_tour.py"]


def test_kr16_tour():
    out = run_example("kr16_tour.py")
    assert "ikine recovers q: True True" in out
    assert "rne == M qdd + C qd + Q + F: True" in out
    assert "batch of poses: (10000, 4, 4)" in out


def test_identification_predicts_unseen_torques():
    out = run_example("identification.py")
    assert "base parameters: 58" in out
    # With 0.5 N m noise on 400 x 6 torques, the fit predicts fresh states to well under 1 %
    # of the largest torque (about 1000 N m), far below what a wrong regrouping would give.
    main = runpy.run_path(str(EXAMPLES / "identification.py"), run_name="example")["main"]
    assert main() < 1e-2
    assert main(noise_nm=0.0) < 1e-9
