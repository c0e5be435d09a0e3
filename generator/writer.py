"""Write a robot's generated files atomically.

The new files are written into a staging folder beside it, then swapped in with two renames,
under a lock on generated/ (the layout is :mod:`kr16_models.layout`): a failure or an interrupt at
any point leaves generated/<robot>/ as it was or whole and new, or, if the process is killed
between the two renames, the previous version whole as ``.<robot>.old``, which the build
compiles in its place and the next writer puts back before it writes.

One member of manifest.json is a measurement, not a product of the description: how long the
generation took (``generation_seconds``). Comparisons ignore that line, and a regeneration
that changes nothing else keeps the folder as it is (the time of the generation that produced
these files stays recorded), so regenerating is byte-identical.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import tempfile
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

from kr16_models import layout

MANIFEST = layout.MANIFEST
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


@contextlib.contextmanager
def robot_lock(target: Path):
    """Hold an exclusive lock on the folder that holds ``target`` (generated/): one writer
    there at a time, so that the cleanup of what an interrupted writer left never meets a live
    one. The operating system releases the lock of a process that dies, and locking the folder
    itself leaves no lock file behind. Where ``flock`` does not exist (Windows) writers are not
    serialised."""
    if fcntl is None:
        yield
        return
    descriptor = os.open(target.parent, os.O_RDONLY)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        os.close(descriptor)  # releases the lock


def recover(target: Path) -> None:
    """Undo what an interrupted writer of ``target`` left (call with the lock held): a swap
    cut between its two renames is completed backwards (the previous version, kept as
    ``.<robot>.old``, goes back in place), then staging folders and the backup are removed."""
    target = Path(target)
    backup = target.parent / layout.backup_name(target.name)
    if backup.is_dir() and not target.exists():
        os.replace(backup, target)
    for leftover in target.parent.glob(layout.staging_prefix(target.name) + "*"):
        shutil.rmtree(leftover, ignore_errors=True)
    if backup.exists():
        shutil.rmtree(backup)


def writable_problem(folder: Path) -> str | None:
    """Why files cannot be written into ``folder`` (created if missing), or None: checked
    before any derivation, so that an unwritable output fails at once."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = tempfile.mkdtemp(prefix=".write-check-", dir=folder)
        os.rmdir(probe)
    except OSError as error:
        return f"cannot write into {folder}: {error.strerror or error}"
    return None


def write_robot(target: Path, files: dict, seconds: float | None = None) -> bool:
    """Replace ``target`` by a folder holding exactly ``files`` (with ``seconds`` recorded as
    the generation time, if given); return whether it changed. A folder that already holds
    these files, with a recorded time if ``seconds`` is given, is left as it is. What an earlier
    interrupted writer left beside ``target`` is cleaned up first (:func:`recover`)."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    with robot_lock(target):
        recover(target)
        if target.is_dir() and _same(target, files) and (seconds is None or _timed(target)):
            return False
        if seconds is not None:
            files = with_timing(files, seconds)
        return _swap_in(target, files)


def _swap_in(target: Path, files: dict) -> bool:
    prefix = f"{layout.staging_prefix(target.name)}{os.getpid()}-"
    staging = Path(tempfile.mkdtemp(prefix=prefix, dir=target.parent))
    # mkdtemp makes a private folder; keep the mode the folder had (or the umask default).
    os.chmod(staging, target.stat().st_mode & 0o7777 if target.is_dir() else 0o777 & ~_umask())
    backup = target.parent / layout.backup_name(target.name)
    try:
        for name, text in files.items():
            with open(staging / name, "w", encoding="utf-8", newline="\n") as stream:
                stream.write(text)
                stream.flush()
                os.fsync(stream.fileno())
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
