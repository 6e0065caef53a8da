"""The report's folder: a manifest of the files the report wrote, and replacing a folder without deleting anything else.

A report folder holds a marker file, :data:`MARKER`, with the manifest: every
file the report wrote, with its size and sha256. ``--out`` may name a folder
that does not exist, an empty folder, or a report whose entries are all its
own unchanged files. Anything else is refused: a folder that is not a report,
a report that holds a file it did not write (or a folder, a link), or one whose
files changed since it wrote them. The user's files are never moved or
deleted; they are never even read.

The target is checked when the run starts and checked again at the moment of
replacing it, after it has been moved aside (so that a file added in between
is seen). If the check fails at the end, the target is put back as it was and
the new report is kept beside it, in ``<out>.new`` (or ``<out>.new-2``, ...),
and the error says so. The previous report is then removed file by file:
only the files its manifest lists, and only while they still hash as listed,
so that nothing else can be deleted even in a race. ``rename(2)`` never
replaces a file or a folder that is not empty, so at worst an empty folder
created in the instant between the last check and the rename is replaced.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import os
import signal
import stat
import sys
import threading
from pathlib import Path
from typing import NamedTuple

from ..errors import ParameterError

__all__ = ["MARKER", "MANIFEST_FORMAT", "Manifest", "check_output_folder", "write_manifest", "read_manifest", "audit",
           "replace", "filesystem_error"]

#: The file that marks a folder as a modelgen report and holds its manifest.
MARKER = ".modelgen-report"

#: The manifest's format number (the ``modelgen_report`` key of the marker's JSON).
MANIFEST_FORMAT = 1

_CHUNK = 1 << 20
#: How many names an error message lists before "and N more".
_SHOWN = 5


def filesystem_error(out: Path, exc: OSError) -> ParameterError:
    """A one-line ParameterError for an OSError met while writing the report ``out``."""
    where = exc.filename if exc.filename is not None else out
    return ParameterError(f"--out {out}: cannot write the report: {exc.strerror or exc} ({where})")


def check_output_folder(out) -> Path:
    """``out`` resolved, if a report may be written there; else a ParameterError saying why (nothing is touched).

    Raises
    ------
    ParameterError
        If ``out`` is a file, a folder that :func:`audit` refuses, or its parent
        is not a folder that can be written.
    """
    try:
        out = Path(out).resolve()
    except (OSError, ValueError) as exc:
        raise ParameterError(f"--out {out!r} is not a usable path: {exc}") from None
    parent = out.parent
    try:
        reason = audit(out)
        parent_is_dir = parent.is_dir()
        parent_exists = parent_is_dir or os.path.lexists(parent)
    except OSError as exc:
        raise filesystem_error(out, exc) from None
    if reason:
        raise ParameterError(f"--out {out} {reason}: refusing to replace it (choose another --out, or move it away)")
    if not parent_is_dir:
        what = "is not a folder" if parent_exists else "does not exist"
        raise ParameterError(f"--out {out}: its parent folder {parent} {what}")
    if not os.access(parent, os.W_OK):
        raise ParameterError(f"--out {out}: cannot write in {parent}")
    return out


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def _entries(folder: Path):
    """Every entry under ``folder`` (not following links): ``(relative posix path, lstat result)``, sorted."""
    out = []
    stack = [Path()]
    while stack:
        rel = stack.pop()
        with os.scandir(folder / rel) as it:
            for entry in it:
                st = entry.stat(follow_symlinks=False)
                path = (rel / entry.name)
                out.append((path.as_posix(), st))
                if stat.S_ISDIR(st.st_mode):
                    stack.append(path)
    return sorted(out)


def write_manifest(folder: Path) -> dict:
    """Write :data:`MARKER` into ``folder``, listing every file and folder under it; returns ``{path: {"sha256", "bytes"}}``.

    Only regular files may be in a report being written; anything else is a
    bug in a stage and raises RuntimeError.
    """
    files, folders = {}, []
    for rel, st in _entries(folder):
        if stat.S_ISDIR(st.st_mode):
            folders.append(rel)
        elif rel != MARKER:
            if not stat.S_ISREG(st.st_mode):
                raise RuntimeError(f"the report being written holds {rel}, which is not a regular file")
            files[rel] = {"sha256": _sha256(folder / rel), "bytes": st.st_size}
    text = json.dumps({"modelgen_report": MANIFEST_FORMAT, "files": files, "folders": folders},
                      indent=1, sort_keys=True)
    (folder / MARKER).write_text(text + "\n", encoding="utf-8")
    return files


class Manifest(NamedTuple):
    """A report's own entries: ``files`` maps a relative path to its ``sha256`` and ``bytes``; ``folders`` is a set."""

    files: dict
    folders: frozenset


def read_manifest(folder: Path) -> Manifest | None:
    """The manifest of the report in ``folder``, or None if it has none that is valid."""
    marker = Path(folder) / MARKER
    try:
        st = marker.lstat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > 16 << 20:
            return None
        data = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("modelgen_report") != MANIFEST_FORMAT:
        return None
    files, folders = data.get("files"), data.get("folders")
    if not isinstance(files, dict) or not isinstance(folders, list):
        return None
    for rel in [*files, *folders]:
        if not isinstance(rel, str) or not _relative(rel) or rel == MARKER:
            return None
    for entry in files.values():
        if (not isinstance(entry, dict) or not isinstance(entry.get("sha256"), str)
                or not isinstance(entry.get("bytes"), int)):
            return None
    return Manifest(files, frozenset(folders) | {p.as_posix() for rel in files for p in Path(rel).parents
                                                 if p != Path()})


def _relative(rel: str) -> bool:
    parts = Path(rel).parts
    return bool(parts) and not Path(rel).is_absolute() and ".." not in parts and rel == Path(rel).as_posix()


def _names(names) -> str:
    names = list(names)
    shown = ", ".join(names[:_SHOWN])
    return shown + (f" and {len(names) - _SHOWN} more" if len(names) > _SHOWN else "")


def audit(folder: Path) -> str | None:
    """Why ``folder`` may not be replaced by a report, or None if it may (it is absent, empty, or an untouched report).

    The reason is the end of a sentence that starts with the folder's name.
    Files that the manifest does not list are never opened.
    """
    try:
        st = os.lstat(folder)
    except (FileNotFoundError, NotADirectoryError):
        return None                                  # absent (the parent is checked on its own)
    if not stat.S_ISDIR(st.st_mode):
        return "exists and is not a folder"
    entries = _entries(folder)
    if not entries:
        return None
    if not any(rel == MARKER for rel, _ in entries):
        return "exists and is not a modelgen report"
    manifest = read_manifest(folder)
    if manifest is None:
        return (f"holds a {MARKER} without a valid manifest of the report's files (an older modelgen wrote it, "
                f"or it was edited), so the files a user added cannot be told apart")
    files = manifest.files
    added, changed = [], []
    for rel, st in entries:
        if rel == MARKER:
            continue
        if stat.S_ISDIR(st.st_mode):
            if rel not in manifest.folders:
                added.append(rel + "/")
        elif rel not in files or not stat.S_ISREG(st.st_mode):
            added.append(rel)
        elif st.st_size != files[rel]["bytes"] or _sha256(folder / rel) != files[rel]["sha256"]:
            changed.append(rel)
    if added:
        return f"holds {len(added)} file(s) the report did not write ({_names(added)})"
    if changed:
        return f"holds {len(changed)} report file(s) changed since the report wrote them ({_names(changed)})"
    return None


def _free_sibling(out: Path, suffix: str) -> Path:
    for k in range(1, 1000):
        candidate = out.with_name(f"{out.name}.{suffix}" + ("" if k == 1 else f"-{k}"))
        if not os.path.lexists(candidate):
            return candidate
    raise ParameterError(f"--out {out}: no free name {out.name}.{suffix}-N beside it")


#: What rename(2) says when the target is taken (a file, or a folder that is not empty).
_TAKEN = (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR)


def _rename_if_free(src: Path, dst: Path) -> bool:
    """``os.rename(src, dst)``; False, with nothing moved, if ``dst`` is taken."""
    try:
        os.rename(src, dst)
    except OSError as exc:
        if exc.errno not in _TAKEN:
            raise
        return False
    return True


def _move_to_sibling(folder: Path, out: Path, suffix: str) -> Path:
    """Rename ``folder`` to the first free ``<out>.<suffix>[-k]``; returns where it went."""
    for _ in range(10):
        target = _free_sibling(out, suffix)
        if _rename_if_free(folder, target):
            return target
    raise ParameterError(f"--out {out}: could not find a free name {out.name}.{suffix}-N beside it")


def _refuse(work: Path, out: Path, reason: str, previous: Path | None = None) -> ParameterError:
    """Keep the new report ``work`` beside ``out``; the error to raise, saying where everything is."""
    kept = _move_to_sibling(work, out, "new")
    where = "left it as it was" if previous is None else f"the previous report is in {previous}"
    return ParameterError(f"--out {out} {reason}: {where}; the new report is in {kept}")


def _remove_own_files(folder: Path, manifest: Manifest | None) -> bool:
    """Delete from ``folder`` the files its manifest lists that still hash as listed, the marker and its emptied folders.

    Returns True if ``folder`` is gone; anything not the report's own is left in it.
    """
    files, folders = manifest if manifest is not None else ({}, frozenset())
    for rel, entry in files.items():
        path = folder / rel
        try:
            st = path.lstat()
            if stat.S_ISREG(st.st_mode) and st.st_size == entry["bytes"] and _sha256(path) == entry["sha256"]:
                path.unlink()
        except FileNotFoundError:
            pass
    if manifest is not None:
        (folder / MARKER).unlink(missing_ok=True)
    for rel in sorted(folders, key=lambda r: -len(Path(r).parts)):
        with contextlib.suppress(OSError):
            (folder / rel).rmdir()
    try:
        folder.rmdir()
    except OSError:
        return False
    return True


@contextlib.contextmanager
def _signals_deferred():
    """Hold Ctrl-C and SIGTERM while the block runs, then deliver the first one to the handler it was meant for."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if handler is not None:                      # None: set outside Python; leave it alone
            previous[sig] = signal.signal(sig, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if caught:
            signal.raise_signal(caught[0])


def replace(work: Path, out: Path) -> int | None:
    """Move the finished report ``work`` (with its manifest) to ``out``; returns how many files of a previous report it replaced.

    Returns None if there was no previous report. Ctrl-C and SIGTERM are held
    while the folders move, so that either the old or the new report is at
    ``out``, never neither.

    Raises
    ------
    ParameterError
        If ``out`` is no longer a folder that :func:`audit` accepts; ``out``
        is left as it was and ``work`` is kept beside it (the message says where).
    """
    with _signals_deferred():
        reason = audit(out)
        if reason:
            raise _refuse(work, out, reason)
        if not os.path.lexists(out):
            if not _rename_if_free(work, out):
                raise _refuse(work, out, audit(out) or "appeared while the report was moved into place")
            return None
        old = _free_sibling(out.with_name(f".{out.name}"), f"old-{os.getpid()}")
        os.rename(out, old)
        reason = audit(old)                          # a file added since the first look is seen now
        if reason:
            raise _refuse(work, out, reason, _put_back(old, out))
        manifest = read_manifest(old)                # None for an empty folder
        try:
            moved = _rename_if_free(work, out)
        except OSError:
            _put_back(old, out)
            raise
        if not moved:
            raise _refuse(work, out, "appeared while the report was moved into place", _put_back(old, out))
    if not _remove_own_files(old, manifest):
        kept = _move_to_sibling(old, out, "kept")
        print(f"modelgen: files added to the previous report while it was replaced are kept in {kept}",
              file=sys.stderr)
    return 0 if manifest is None else len(manifest.files)


def _put_back(old: Path, out: Path) -> Path | None:
    """Move the previous report back to ``out``; if something took its place meanwhile, to ``<out>.previous``."""
    return None if _rename_if_free(old, out) else _move_to_sibling(old, out, "previous")
