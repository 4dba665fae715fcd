"""Folder-level atomic commits and the writer's lock (no Blender, no numpy).

``writing(folder, drop)`` locks ``folder`` (an exclusive ``flock`` on
``.<name>.prismlab-lock`` beside it; a second writer is refused at once with
one ``InputError`` naming the folder), yields an empty staging folder beside
it, and when the body returns carries the old folder's other files over
(hard links) and swaps the staging folder into place in one atomic step
(Linux ``renameat2(RENAME_EXCHANGE)``; elsewhere two renames, repaired by the
next writer).  A kill at any instant leaves the complete old folder or the
complete new one; scratch beside it is removed by the next writer.  The
promises and their tests: ``docs/reliability.md``.
"""
from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import os
import secrets
import shutil
import stat
from pathlib import Path
from typing import Callable, Iterable, Iterator

from ..scene.errors import InputError, shorten

LOCK_SUFFIX = ".prismlab-lock"
NEW_TAG = ".prismlab-new."
OLD_TAG = ".prismlab-old."
SCRATCH = ".prismlab-scratch"
"""Subfolder of a staging folder for a writer's own scratch files; never committed."""

RENDER_FILES = ("before.exr", "after.exr", "scene.json")
ANALYSIS_FILES = (
    "measurements.csv", "distortion.csv", "table1.md", "table1.csv", "table2.md", "table2.csv",
    "summary.json", "double_exposure.png", "distortion.png",
)
FIT_FILES = ("opencv_fit.json", "opencv_fit.md")


def canonical(folder: Path) -> Path:
    """The absolute path a writer stages beside and locks ("." has no name; a symlink is followed)."""
    folder = Path(os.path.abspath(folder))
    return folder.resolve() if folder.is_symlink() else folder


def lock_path(folder: Path) -> Path:
    folder = Path(folder)
    return folder.parent / f".{folder.name}{LOCK_SUFFIX}"


def _scratch_siblings(folder: Path) -> list[Path]:
    """Staging and moved-aside folders of earlier writers of ``folder`` (left by a kill)."""
    parent = folder.parent
    if not parent.is_dir():
        return []
    out = []
    for tag in (NEW_TAG, OLD_TAG):
        out += sorted(parent.glob(f".{_glob_escape(folder.name)}{tag}*"))
    return out


def _glob_escape(name: str) -> str:
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)


@contextlib.contextmanager
def locked(folder: Path, create_parent: bool = False) -> Iterator[None]:
    """Hold the writer's lock of ``folder``; ``InputError`` naming the folder if another process holds it."""
    shown, folder = folder, canonical(folder)
    path = lock_path(folder)
    if not create_parent and not folder.parent.is_dir():
        raise InputError(f"{shown}: not a folder")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"{shown}: cannot create the output folder ({exc.strerror})") from None
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            raise InputError(f"{shown}: cannot lock the folder ({exc.strerror} creating {path.name} beside it)") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise InputError(f"{shown}: another prismlab process is writing this folder; "
                                 "try again when it has finished") from None
            raise InputError(f"{shown}: cannot lock the folder ({exc.strerror})") from None
        # The holder before us may have unlinked the file after we opened it: lock the file on disk.
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


def recover(folder: Path) -> None:
    """Repair what a killed writer left (call with the lock held): restore a folder moved aside by the
    two-rename fallback, then remove every staging and moved-aside folder."""
    folder = Path(folder)
    siblings = _scratch_siblings(folder)
    if not os.path.lexists(folder):
        aside = [p for p in siblings if OLD_TAG in p.name and p.is_dir()]
        if aside:
            os.rename(aside[0], folder)
            siblings = _scratch_siblings(folder)
    for p in siblings:
        _remove(p)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


def check_writable(folder: Path, what: str) -> None:
    """Refuse (one line) a folder that exists and cannot be rewritten: not a folder, read-only, or its
    parent read-only (the new folder is staged beside it)."""
    folder = Path(folder)
    if os.path.lexists(folder) and not folder.is_dir():
        raise InputError(f"{folder}: not a folder")
    if folder.is_dir():
        for p in (folder, folder.parent):
            if not os.access(p, os.W_OK | os.X_OK):
                raise InputError(f"{folder}: {what} writes into this folder, but "
                                 f"{'it' if p == folder else 'the folder holding it'} is not writable")


def check_names_free(folder: Path, names: Iterable[str], what: str) -> None:
    """Refuse (one line) when one of the files ``what`` writes into ``folder`` exists as something else
    than a regular file (a folder in the way is never removed)."""
    for name in sorted(names):
        path = Path(folder) / name
        if os.path.lexists(path) and (path.is_symlink() or not path.is_file()):
            raise InputError(f"{path}: in the way: {what} writes a file of this name; move it away")


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux renameat2 RENAME_EXCHANGE); False where unsupported."""
    fn = getattr(_libc(), "renameat2", None) if _libc() is not None else None
    if fn is None:
        return False
    fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    fn.restype = ctypes.c_int
    at_fdcwd, rename_exchange = -100, 2
    rc = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


_LIBC: list = []


def _libc():
    if not _LIBC:
        try:
            _LIBC.append(ctypes.CDLL(None, use_errno=True))
        except OSError:
            _LIBC.append(None)
    return _LIBC[0]


def _carry_over(old: Path, new: Path, drop: Callable[[str], bool]) -> None:
    """Hard-link (or copy) every entry of ``old`` not dropped and not already staged into ``new``; into a
    folder staged anew (a report's photograph) the old one's entries are carried the same way."""
    for entry in old.iterdir():
        name = entry.name
        if drop(name):
            continue
        if os.path.lexists(new / name):
            if _real_dir(entry) and _real_dir(new / name):
                _carry_over(entry, new / name, drop)
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.copytree(entry, new / name, symlinks=True, copy_function=_link_or_copy)
        else:
            _link_or_copy(entry, new / name)


def _real_dir(path: Path) -> bool:
    return path.is_dir() and not path.is_symlink()


def _link_or_copy(src, dst) -> None:
    if os.path.islink(src):
        os.symlink(os.readlink(src), dst)
        return
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def _commit(folder: Path, stage: Path) -> None:
    """Put ``stage`` in place of ``folder`` whole; the old folder is removed."""
    if not os.path.lexists(folder):
        os.rename(stage, folder)
        return
    if _exchange(stage, folder):
        _remove(stage)  # now holds the old folder
        return
    aside = stage.with_name(stage.name.replace(NEW_TAG, OLD_TAG))
    os.rename(folder, aside)  # a kill here leaves no folder: recover() renames the aside back
    os.rename(stage, folder)
    _remove(aside)


@contextlib.contextmanager
def writing(folder: Path, drop: Callable[[str], bool] | Iterable[str] = (), what: str = "prismlab",
            lock: bool = True) -> Iterator[Path]:
    """Commit a new version of ``folder`` whole.

    Yields an empty staging folder beside ``folder``; write the new files
    there.  On return the old folder's entries not ``drop``-ped (a set of
    names or a predicate) and not staged are carried over, and the staging
    folder replaces ``folder`` atomically.  On an exception nothing changes.
    ``lock=False`` when the caller already holds ``locked(folder)``.
    """
    shown = Path(folder)
    check_writable(shown, what)
    folder = canonical(folder)
    if not callable(drop):
        names = frozenset(drop)
        drop = names.__contains__
    with locked(shown, create_parent=True) if lock else contextlib.nullcontext():
        try:
            recover(folder)
            stage = folder.parent / f".{folder.name}{NEW_TAG}{secrets.token_hex(4)}"
            stage.mkdir()
            if folder.is_dir():
                stage.chmod(stat.S_IMODE(folder.stat().st_mode))
        except OSError as exc:
            raise InputError(f"{shown}: cannot stage the new folder beside it ({exc.strerror})") from None
        try:
            yield stage
            _remove(stage / SCRATCH)
            if folder.is_dir():
                _carry_over(folder, stage, drop)
            inside = _cwd_inside(folder)
            _commit(folder, stage)
            if inside is not None:  # this process's working folder was swapped away: follow it
                with contextlib.suppress(OSError):
                    os.chdir(folder / inside)
        except OSError as exc:
            raise InputError(f"{shown}: cannot write the folder ({exc.strerror})") from None
        finally:
            if stage.exists():
                _remove(stage)


def _cwd_inside(folder: Path) -> Path | None:
    try:
        return Path(os.getcwd()).relative_to(folder)
    except (OSError, ValueError):
        return None


def scratch(stage: Path) -> Path:
    """A scratch folder inside ``stage`` that is removed before the commit."""
    path = Path(stage) / SCRATCH
    path.mkdir(exist_ok=True)
    return path


WRITTEN_FILES = frozenset((*RENDER_FILES, *ANALYSIS_FILES, *FIT_FILES))
"""Every file prismlab writes into a render folder: all that a new render (``--force``) may remove.  A fixed
list: never a name read from a file in the folder (a ``summary.json`` listing ``NOTES.txt`` deleted it)."""


def render_drop(folder: Path) -> Callable[[str], bool]:
    """What a new render drops from the old folder: the old render, every output derived from it and
    prismlab's own scratch; the user's files stay."""
    return lambda name: name in WRITTEN_FILES or name.startswith(".prismlab")


def default_out_dir(scene_path: str | Path) -> Path:
    """``renders/<scene file stem>/`` below the working directory; a stem that is no plain folder name
    (``...toml`` has the stem ``..``: the working directory itself) is refused."""
    stem = Path(scene_path).stem
    if not stem or stem.startswith(".") or not stem.isprintable():
        raise InputError(f"{shorten(str(scene_path), 120)}: its name gives no output folder "
                         f"(renders/{shorten(stem, 40)}); give --out")
    return Path("renders") / stem


def check_out_dir(out_dir: Path, force: bool) -> None:
    """Refuse an output path that is a file or cannot be created or written, or a non-empty folder
    without ``force``."""
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: the output path exists and is not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not force:
        raise InputError(f"{out_dir}: the output folder is not empty; use --force to write into it")
    existing = next(p for p in (out_dir, *out_dir.parents) if p.exists())
    if not existing.is_dir():
        raise InputError(f"{out_dir}: cannot create the output folder: {existing} is not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"{out_dir}: cannot write the output folder: {existing} is not writable")
