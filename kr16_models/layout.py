"""The layout of a folder of generated robots (``generated/``), as the generator writes it and
the build reads it.

``generated/<robot>/`` holds one robot's files and its ``manifest.json``. The generator writes a
new version into a staging folder beside it, ``.<robot>.new-<pid>-<random>``, then swaps it in
with two renames (``<robot>`` to ``.<robot>.old``, the staging folder to ``<robot>``) while it
holds a lock on the folder; a writer that is killed leaves at worst a staging folder
or a backup behind, and between the two renames ``<robot>`` is missing while
``.<robot>.old`` holds the previous version, whole. :func:`robot_folders` is what a build
compiles: every robot's folder, or that backup where a swap was cut between its renames, each
checked against its manifest; names starting with a dot are never robots.

Plain Python (no NumPy, no SymPy): setup.py, the generator and the runtime use it.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

MANIFEST = "manifest.json"


#: What follows ``.<robot>`` in a staging folder's name, and in the backup's.
STAGING_MARK, BACKUP_SUFFIX = ".new-", ".old"


def _robot(robot) -> str:
    # This module is loaded by path from setup.py: its checks need nothing of the package.
    if not isinstance(robot, str):
        raise TypeError(f"robot: expected a robot's name (str), got {type(robot).__name__}")
    if not (robot.isidentifier() or robot == "*"):  # "*": every robot, in a glob pattern
        raise ValueError(f"robot: expected a robot's name (an identifier) or '*', got "
                         f"{robot!r:.80}")
    return robot


def _folder(value, name) -> Path:
    if isinstance(value, (bytes, bytearray)) or not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{name}: expected a path (str or os.PathLike), got "
                        f"{type(value).__name__}")
    return Path(value)


def staging_prefix(robot: str) -> str:
    return f".{_robot(robot)}{STAGING_MARK}"


def backup_name(robot: str) -> str:
    return f".{_robot(robot)}{BACKUP_SUFFIX}"


class LayoutError(RuntimeError):
    """A folder of generated robots that cannot be built as it is (names the folder)."""


def folder_problem(folder: Path) -> str | None:
    """Why ``folder`` is not a whole generated robot (a file missing or not the one its
    manifest lists), or None."""
    manifest_path = _folder(folder, "folder") / MANIFEST
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
        listed = manifest["files"]
    except (OSError, ValueError, KeyError, TypeError) as error:
        return f"{manifest_path} cannot be read as a manifest ({error})"
    for name, digest in sorted(listed.items()):
        try:
            data = (Path(folder) / name).read_bytes()
        except OSError:
            return f"{folder / name} is missing"
        if hashlib.sha256(data).hexdigest() != digest:
            return f"{folder / name} is not the file its manifest lists"
    return None


def robot_folders(generated) -> dict:
    """``{robot: folder}`` of every robot in ``generated``: ``generated/<robot>`` or, where a
    generator was stopped between the two renames of its swap, the previous version kept as
    ``.<robot>.old``. Staging folders and other dot-entries are ignored. Raises
    :class:`LayoutError` naming the folder when one is not whole, or when its manifest names
    another robot."""
    generated = _folder(generated, "generated")
    folders = {}
    if not generated.is_dir():
        return folders
    for entry in sorted(generated.iterdir()):
        if entry.name.startswith(".") or not (entry / MANIFEST).is_file():
            continue
        folders[entry.name] = entry
    for entry in sorted(generated.glob(backup_name("*"))):
        robot = entry.name[1:-len(BACKUP_SUFFIX)]
        if robot not in folders and (entry / MANIFEST).is_file():
            folders[robot] = entry
    for robot, folder in folders.items():
        problem = folder_problem(folder)
        if problem:
            raise LayoutError(f"{problem}: regenerate it with `kr16-models generate {robot}`")
        recorded = json.loads((folder / MANIFEST).read_text(encoding="utf-8")).get("robot")
        if recorded != robot:
            raise LayoutError(f"{folder / MANIFEST} is robot {recorded!r}, not {robot!r}")
    return folders


def leftovers(generated) -> list:
    """Staging folders and backups that interrupted generations left in ``generated``."""
    generated = _folder(generated, "generated")
    if not generated.is_dir():
        return []
    return sorted(p for p in generated.iterdir()
                  if p.name.startswith(".")
                  and (STAGING_MARK in p.name or p.name.endswith(BACKUP_SUFFIX)))
