"""Output folders written whole or not at all, and never at the expense of files gyroavoid did not write.

A command that writes a folder (``run --out DIR``, ``report --out DIR``) writes everything into
a fresh folder created beside DIR (``.DIR.partial-XXXX``, made by :func:`tempfile.mkdtemp`, so
no link planted in DIR is ever followed) and moves it into place only when every file is
complete. An earlier result in DIR is replaced only then; files in DIR that gyroavoid did not
write are carried over untouched. A failed command removes its own partial folder and leaves
DIR as it was.

DIR must be new, empty, or an earlier output of the same command: a folder that holds other
files, the working directory or one of its parents is refused. Each output folder holds
:data:`MANIFEST` (the files it wrote, the command, the gyroavoid version and the time).

Commands that add files to an existing run folder (``show``, ``animate``) render into a
fresh folder beside it as well and then replace each file by ``os.replace`` (which replaces a
planted link instead of writing through it).
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["OutputError", "MANIFEST", "RUN_FILES", "check_target", "staged_folder", "staged_files", "read_manifest",
           "write_text_atomic"]

MANIFEST = "gyroavoid-output.json"
#: the files a run folder may hold (earlier gyroavoid versions wrote them without a manifest)
RUN_FILES = ("metrics.json", "trajectory.npz", "scene.json", "figure.png", "replay.html", "animation.mp4",
             "animation.gif")


class OutputError(ValueError):
    """The output folder cannot be used (bad input: exit 2). One line."""


def read_manifest(folder: Path) -> dict | None:
    """The manifest of an output folder, or None (absent, unreadable, a link, or not ours)."""
    p = Path(folder) / MANIFEST
    try:
        if p.is_symlink() or not p.is_file() or p.stat().st_size > 1_000_000:
            return None
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("format") != "gyroavoid-output" or \
            not isinstance(data.get("files"), list) or not all(isinstance(f, str) for f in data["files"]):
        return None
    return data


def _ours(folder: Path, kind: str) -> set[str] | None:
    """The names in ``folder`` an earlier ``kind`` output wrote, or None if it is not one."""
    man = read_manifest(folder)
    if man is not None:    # in a run folder the run's file names are reserved (no stale view beside new results)
        return set(man["files"]) | {MANIFEST} | (set(RUN_FILES) if kind == "run" else set()) \
            if man.get("kind") == kind else None
    if kind == "run":                   # a run folder of gyroavoid <= 0.2 (no manifest): only its file names
        try:
            names = os.listdir(folder)
        except OSError:
            return None
        if names and all(n in RUN_FILES or (n.endswith(".tmp") and n[:-4] in RUN_FILES) for n in names):
            return set(names)
    return None


def check_target(out: str | os.PathLike, kind: str, option: str = "--out") -> Path:
    """The folder ``out`` as an absolute path, after checking that ``kind`` output may go there.

    Raises :class:`OutputError` for an empty path, a path that exists and is not a folder, the
    working directory or one of its parents, or a folder holding files that are not an earlier
    ``kind`` output.
    """
    if os.fspath(out) == "" or not str(out).strip():
        raise OutputError(f"{option}: must be a folder path, got an empty string")
    p = Path(os.path.abspath(os.fspath(out)))
    if p.is_symlink():                  # a link the user names is followed, once
        p = Path(os.path.realpath(p))
    cwd = Path(os.path.realpath(os.getcwd()))
    if p == cwd or p in cwd.parents or p == Path(p.anchor):
        raise OutputError(f"{option}: {out} is the working directory or one of its parents; name a new folder")
    if p.exists() or p.is_symlink():
        if not p.is_dir():
            raise OutputError(f"{option}: {out} exists and is not a directory")
        try:
            entries = os.listdir(p)
        except OSError as err:
            raise OutputError(f"{option}: cannot read {out}: {err.strerror or err}") from None
        if entries and _ours(p, kind) is None:
            raise OutputError(f"{option}: {out} is not empty and holds no earlier gyroavoid {kind} output "
                              f"(no {MANIFEST}); name a new or empty folder")
    return p


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def fresh_dir(parent: Path, prefix: str) -> Path:
    """A new folder in ``parent`` (mkdtemp: unique, created by us) with the usual permissions."""
    p = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    os.chmod(p, 0o777 & ~_umask())
    return p


def private_file(folder: Path, prefix: str, suffix: str = ".tmp") -> tuple[int, str]:
    """(fd, path) of a new file in ``folder`` (mkstemp: O_EXCL, never a planted link) with the
    usual permissions."""
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=folder)
    os.chmod(tmp, 0o666 & ~_umask())
    return fd, tmp


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through a private temporary file in the same folder
    (:func:`private_file`) and ``os.replace``: never half-written, never through a planted link."""
    path = Path(path)
    fd, tmp = private_file(path.parent, "." + path.name + ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def _write_manifest(folder: Path, kind: str, files: list[str], extra: dict | None = None) -> None:
    from importlib.metadata import PackageNotFoundError, version
    try:
        ver = version("gyroavoid")
    except PackageNotFoundError:  # pragma: no cover
        ver = "unknown"
    data = {"format": "gyroavoid-output", "kind": kind, "version": ver,
            "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "files": sorted(files)}
    data.update(extra or {})
    fd, tmp = private_file(folder, ".manifest-")
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        json.dump(data, fh, indent=1)
        fh.write("\n")
    os.replace(tmp, folder / MANIFEST)


@contextmanager
def staged_folder(target: Path, kind: str, extra: dict | None = None) -> Iterator[Path]:
    """Yield a fresh folder beside ``target`` (checked by :func:`check_target`); on success it
    becomes ``target`` (an earlier output there replaced, other files carried over); on any
    exception it is removed and ``target`` is left as it was."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = fresh_dir(target.parent, f".{target.name}.partial-")
    try:
        yield stage
        files = [n for n in os.listdir(stage) if n != MANIFEST]
        _write_manifest(stage, kind, files, extra)
        _swap_in(stage, target, kind)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise


def _swap_in(stage: Path, target: Path, kind: str) -> None:
    if not target.exists():
        os.rename(stage, target)
        return
    ours = _ours(target, kind) or set()
    old = fresh_dir(target.parent, f".{target.name}.previous-")
    os.rename(target, old)              # replaces the empty folder 'old'
    try:
        os.rename(stage, target)
    except BaseException:
        os.rename(old, target)
        raise
    for name in os.listdir(old):        # files gyroavoid did not write stay where they were
        if name not in ours and not (target / name).exists() and not (target / name).is_symlink():
            os.rename(old / name, target / name)
    shutil.rmtree(old, ignore_errors=True)   # rmtree unlinks links, never follows them


@contextmanager
def staged_files(target: Path, kind: str, replaces: tuple[str, ...] = ()) -> Iterator[Path]:
    """Yield a fresh folder beside the existing output folder ``target``; on success each file
    written there replaces its namesake in ``target`` (``os.replace``: a link is replaced, not
    followed), the files named in ``replaces`` (gyroavoid's own, e.g. the animation in the other
    format) are removed, and the manifest is updated; on an exception nothing in ``target`` changes."""
    target = Path(target)
    stage = fresh_dir(target.parent, f".{target.name}.partial-")
    try:
        yield stage
        names = sorted(os.listdir(stage))
        for name in names:
            dest = target / name
            if dest.is_dir() and not dest.is_symlink():
                raise IsADirectoryError(f"{dest} is a folder")
        for name in names:
            os.replace(stage / name, target / name)
        gone = set()
        for name in replaces:
            p = target / name
            if name not in names and (p.is_symlink() or p.is_file()):
                p.unlink()          # unlinks a link itself, never its target
                gone.add(name)
        man = read_manifest(target)
        files = sorted((set(man["files"] if man else [n for n in RUN_FILES if (target / n).is_file()]) | set(names))
                       - gone)
        extra = {k: v for k, v in (man or {}).items() if k not in ("format", "kind", "version", "written", "files")}
        _write_manifest(target, kind, files, extra)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
