"""The benchmarks' compiled helpers, built once: :func:`cached_binary`."""

from __future__ import annotations

import hashlib
import shlex
import subprocess
from pathlib import Path

#: Where the binaries are kept, by a hash of their source and command.
BUILD = Path(__file__).resolve().parents[1] / "build" / "bench"


def cached_binary(name: str, source: Path, command: list) -> Path:
    """``command`` (a compiler command without ``-o``) run once per content of ``source`` and
    per command, into ``build/bench/<name>-<hash>``; the binary's path. A failed build raises
    RuntimeError with the command and the compiler's last messages, and leaves no binary."""
    key = hashlib.sha256(source.read_bytes() + " ".join(command).encode()).hexdigest()[:16]
    binary = BUILD / f"{name}-{key}"
    if not binary.exists():
        BUILD.mkdir(parents=True, exist_ok=True)
        staging = binary.with_suffix(".tmp")
        result = subprocess.run(command + ["-o", str(staging)], capture_output=True, text=True)
        if result.returncode:
            raise RuntimeError(f"{shlex.join(command)}\n{result.stderr[-3000:]}")
        staging.replace(binary)
    return binary
