"""How fast Ctrl-C stops a parallel `kr16-models generate`, and what it leaves.

Starts `generate kr16 kr16_mdh --jobs 2` into a temporary folder in its own process group,
sends SIGINT to the group (what a terminal's Ctrl-C does) a few seconds into the derivation,
and prints the time from the signal to the exit of the command, its exit code, and whether the
output folder is as it was (empty).

    python benchmarks/interrupt.py [--after SECONDS] [--runs N]
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def one_run(after: float) -> tuple:
    with tempfile.TemporaryDirectory() as output:
        process = subprocess.Popen(
            [sys.executable, "-m", "kr16_models.generator.cli", "generate", "kr16", "kr16_mdh", "--jobs", "2",
             "--output", output], cwd=ROOT, start_new_session=True,
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        time.sleep(after)
        sent = time.perf_counter()
        os.killpg(process.pid, signal.SIGINT)
        _, stderr = process.communicate(timeout=600)
        seconds = time.perf_counter() - sent
        left = sorted(p.name for p in Path(output).iterdir())
        return seconds, process.returncode, left, stderr.strip().splitlines()[-1:]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--after", type=float, default=8.0, help="seconds before Ctrl-C")
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    for run in range(args.runs):
        seconds, code, left, last = one_run(args.after)
        print(f"run {run + 1}: stopped {seconds:.2f} s after Ctrl-C, exit {code}, "
              f"output folder {'unchanged (empty)' if not left else left}; last line: {last}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
