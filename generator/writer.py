"""Write a robot's generated files atomically.

The new files are written into a temporary sibling folder, then swapped in with two renames;
a failure or an interrupt at any point before the swap leaves generated/<robot>/ exactly as it
was, and the swap itself never leaves the folder half-written.

One member of manifest.json is a measurement, not a product of the description: how long the
generation took (``generation_seconds``). Comparisons ignore that line, and a regeneration
that changes nothing else keeps the folder as it is (the time of the generation that produced
these files stays recorded), so regenerating is byte-identical.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from pathlib import Path

MANIFEST = "manifest.json"
TIMING_KEY = "generation_seconds"
_TIMING_LINE = re.compile(rb'\n  "' + TIMING_KEY.encode() + rb'": [0-9.]+,?(?=\n)')


def with_timing(files: dict, seconds: float) -> dict:
    """``files`` with the generation time recorded in the manifest."""
    manifest = json.loads(files[MANIFEST])
    manifest[TIMING_KEY] = round(seconds, 1)
    return {**files, MANIFEST: json.dumps(manifest, indent=2, sort_keys=True) + "\n"}


def _comparable(name: str, data: bytes) -> bytes:
    """The bytes a comparison looks at: all of them, but the manifest's timing line."""
    return _TIMING_LINE.sub(b"", data) if name == MANIFEST else data


def write_robot(target: Path, files: dict, seconds: float | None = None) -> bool:
    """Replace ``target`` by a folder holding exactly ``files`` (with ``seconds`` recorded as
    the generation time, if given); return whether it changed. A folder that already holds
    these files, with a recorded time if ``seconds`` is given, is left as it is."""
    target = Path(target)
    if target.is_dir() and _same(target, files) and (seconds is None or _timed(target)):
        return False
    if seconds is not None:
        files = with_timing(files, seconds)
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.new-", dir=target.parent))
    # mkdtemp makes a private folder; keep the mode the folder had (or the umask default).
    os.chmod(staging, target.stat().st_mode & 0o7777 if target.is_dir() else 0o777 & ~_umask())
    backup = target.parent / f".{target.name}.old"
    try:
        for name, text in files.items():
            with open(staging / name, "w", encoding="utf-8", newline="\n") as stream:
                stream.write(text)
                stream.flush()
                os.fsync(stream.fileno())
        if backup.exists():
            shutil.rmtree(backup)
        if target.exists():
            os.replace(target, backup)
        os.replace(staging, target)
    except BaseException:
        if backup.exists() and not target.exists():
            os.replace(backup, target)
        shutil.rmtree(staging, ignore_errors=True)
        raise
    shutil.rmtree(backup, ignore_errors=True)
    return True


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _same(folder: Path, files: dict) -> bool:
    return not differences(folder, files)


def _timed(folder: Path) -> bool:
    path = folder / MANIFEST
    return path.is_file() and _TIMING_LINE.search(path.read_bytes()) is not None


def differences(folder: Path, files: dict) -> list:
    """Names of the files that differ between ``folder`` and ``files`` (missing, extra, or not
    byte-identical: a changed line ending is a difference; the manifest's timing line is not
    compared)."""
    folder = Path(folder)
    present = {p.name for p in folder.iterdir() if p.is_file()} if folder.is_dir() else set()
    names = sorted(present | set(files))
    return [name for name in names
            if name not in files or name not in present
            or _comparable(name, (folder / name).read_bytes())
            != _comparable(name, files[name].encode("utf-8"))]
