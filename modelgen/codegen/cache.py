"""The build cache: content-addressed folders whose every file's sha256 is recorded when complete and checked before use.

A cache entry is a folder ``<name>-<digest>`` (the digest hashes what the
build depends on) holding the sources, the compiled library and a marker,
``COMPLETE``, written last, that lists the sha256 of every other file. An
entry is used only when its marker is valid and every file matches its hash
(as ccache and Bazel check their outputs); anything else is rebuilt, with a
warning. Builds happen in a private ``.build-*`` folder under a per-entry
lock and are renamed into place, so a reader never sees half an entry and
two processes building the same entry wait for each other instead of
racing. The hashes catch truncated, overwritten and planted files; they do
not protect against someone who may write to the cache folder and rewrites
the marker too, so the cache is only as trusted as its folder (a new one is
created readable by its owner only).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import stat
import tempfile
import time
import warnings
from pathlib import Path

from ..errors import BuildError
from .paths import cache_root

try:
    import fcntl
except ImportError:          # not POSIX: builds still rename into place, without waiting for each other
    fcntl = None

__all__ = ["MARKER", "STALE_AGE", "CacheError", "resolve", "writable", "unwritable", "sha256", "hash_sources", "open_verified", "verify", "write_marker", "entry_lock", "clean_stale", "discard", "atomic_write", "read_recorded", "write_recorded", "read_regular"]

#: The completion marker of an entry, written last.
MARKER = "COMPLETE"
#: A ``.build-*`` or ``.trash-*`` folder whose lock cannot be tested (no ``fcntl``) is removed after this many seconds.
STALE_AGE = 30 * 60
_MARKER_FORMAT = 2
_MARKER_LIMIT = 1 << 20       # a marker lists a handful of hashes; anything larger is not one


class CacheError(Exception):
    """Why an entry failed verification (internal: it leads to a rebuild, never to the user)."""


def resolve(cache_dir=None) -> tuple[Path, str]:
    """The cache folder (``cache_dir``, or the default of :func:`~modelgen.codegen.paths.cache_root`) and its origin."""
    if cache_dir is not None:
        return Path(cache_dir), "given as cache_dir / --cache-dir; MODELGEN_CACHE sets the default"
    return cache_root()


def writable(cache_dir=None) -> Path:
    """The cache folder, created if needed (mode 0700) and checked writable.

    Raises
    ------
    BuildError
        In one line, naming the folder and ``MODELGEN_CACHE``, when it cannot
        be created or written (a read-only or virtual file system, a file in
        the way, no permission).
    """
    folder, origin = resolve(cache_dir)
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        if not folder.is_dir():
            raise NotADirectoryError(20, "not a folder")
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise unwritable(folder, origin, exc) from None
    return folder


def unwritable(folder: Path, origin: str, exc: OSError) -> BuildError:
    """The one-line error of a cache folder that cannot be written."""
    reason = exc.strerror or str(exc)
    return BuildError(f"cannot write the build cache {folder} ({origin}): {reason}; "
                      f"set MODELGEN_CACHE to a writable folder")


def _open(path: Path | str) -> int:
    """A read-only descriptor of the regular file ``path`` (a symbolic link or anything else: :class:`CacheError`)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError as exc:
        raise CacheError(f"{Path(path).name}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise CacheError(f"{Path(path).name} is not a regular file")
    return fd


def hash_sources(h, files: dict) -> None:
    """Feed a model's sources ``{file name: bytes}`` to the hash ``h``, in name order: each name, NUL, its bytes, NUL."""
    for name in sorted(files):
        h.update(name.encode() + b"\0" + files[name] + b"\0")


def _sha256_fd(fd: int) -> str:
    h = hashlib.sha256()
    os.lseek(fd, 0, os.SEEK_SET)
    for block in iter(lambda: os.read(fd, 1 << 20), b""):
        h.update(block)
    return h.hexdigest()


def sha256(path: Path | str) -> str:
    """The sha256 of a regular file (a symbolic link is refused: :class:`CacheError`)."""
    fd = _open(path)
    try:
        return _sha256_fd(fd)
    finally:
        os.close(fd)


def open_verified(path: Path | str, digest: str) -> int:
    """A read-only descriptor of ``path`` once its content matches ``digest``: load what was hashed through it.

    The caller owns (and closes) the descriptor.

    Raises
    ------
    CacheError
        If it is not a regular file or its sha256 differs.
    """
    fd = _open(path)
    if _sha256_fd(fd) != digest:
        os.close(fd)
        raise CacheError(f"{Path(path).name} does not match the sha256 recorded when it was built")
    return fd


def read_regular(path: Path | str) -> bytes:
    """The content of the regular file ``path`` (a symbolic link or anything else: :class:`CacheError`)."""
    fd = _open(path)
    try:
        with os.fdopen(fd, "rb", closefd=False) as f:
            return f.read()
    except OSError as exc:                     # a read error is the entry's, as an open error is
        raise CacheError(f"{Path(path).name}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def write_recorded(data_path: Path, record_path: Path, data: bytes, **fields) -> None:
    """Keep ``data`` at ``data_path`` and then, last, its record: ``fields`` with its size and sha256 (the record's
    presence means the entry is complete). ``OSError`` if the folder cannot be written."""
    atomic_write(data_path, data)
    record = {**fields, "size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    atomic_write(record_path, json.dumps(record, sort_keys=True).encode())


def read_recorded(data_path: Path, record_path: Path, **expected) -> bytes:
    """The bytes kept by :func:`write_recorded`, once its record holds ``expected`` and their size and sha256
    match it; the bytes checked are the bytes returned, read from regular files only.

    Raises
    ------
    CacheError
        Naming why the entry is not usable (a file missing or not a regular file, the record another key's,
        the content not what was recorded).
    """
    try:
        record = json.loads(read_regular(record_path))
    except ValueError as exc:
        raise CacheError(f"its record cannot be read ({type(exc).__name__})") from None
    if not isinstance(record, dict) or any(record.get(k) != v for k, v in expected.items()):
        raise CacheError("its record is not this key's")
    data = read_regular(data_path)
    if len(data) != record.get("size") or hashlib.sha256(data).hexdigest() != record.get("sha256"):
        raise CacheError("its content does not match the sha256 recorded when it was kept")
    return data


def write_marker(folder: Path, **record) -> dict:
    """Hash every file of ``folder`` and write the marker listing them, atomically; returns the marker."""
    artifacts = {p.name: sha256(p) for p in sorted(folder.iterdir()) if p.name != MARKER}
    marker = {"format": _MARKER_FORMAT, "artifacts": artifacts, **record}
    atomic_write(folder / MARKER, json.dumps(marker, indent=1, sort_keys=True).encode())
    return marker


def verify(folder: Path, required=()) -> dict:
    """The marker of the entry ``folder`` once every file it lists matches its sha256.

    Parameters
    ----------
    folder : Path
    required : sequence of str
        Files that must be among the listed ones (the library to load).

    Raises
    ------
    CacheError
        Saying what is wrong: no marker, an unreadable or foreign marker, a
        missing file, a file that is not regular, or a hash that differs.
    """
    path = folder / MARKER
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
        with os.fdopen(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise CacheError("the marker is not a regular file")
            data = fh.read(_MARKER_LIMIT + 1)
    except FileNotFoundError:
        raise CacheError("it has no completion marker (an interrupted or foreign build)") from None
    except OSError as exc:
        raise CacheError(f"its marker cannot be read: {exc.strerror or exc}") from None
    try:
        marker = json.loads(data) if len(data) <= _MARKER_LIMIT else None
    except (ValueError, UnicodeDecodeError):
        marker = None
    if not isinstance(marker, dict) or marker.get("format") != _MARKER_FORMAT \
            or not isinstance(marker.get("artifacts"), dict):
        raise CacheError("its marker is not one this version of modelgen writes (no file hashes)")
    artifacts = marker["artifacts"]
    missing = [name for name in required if name not in artifacts]
    if missing:
        raise CacheError(f"its marker does not list {', '.join(missing)}")
    for name, digest in sorted(artifacts.items()):
        if not isinstance(name, str) or Path(name).name != name or name in ("", ".", ".."):
            raise CacheError(f"its marker lists a file outside the entry: {name!r}")
        if sha256(folder / name) != digest:
            raise CacheError(f"{name} does not match the sha256 recorded when it was built")
    return marker


@contextlib.contextmanager
def entry_lock(cache: Path, key: str):
    """Hold the build lock of entry ``key`` (an ``flock`` on ``.lock-<key>``); a no-op without ``fcntl``."""
    if fcntl is None:
        yield
        return
    fd = os.open(cache / f".lock-{key}", os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)             # closing releases the lock; a killed process releases it too


def _owner_gone(cache: Path, key: str, folder: Path) -> bool:
    """Whether no live build holds the lock of ``key`` (so its ``.build-*``/``.trash-*`` folder is debris)."""
    if fcntl is None:
        try:
            return time.time() - folder.stat().st_mtime > STALE_AGE
        except OSError:
            return False
    try:
        fd = os.open(cache / f".lock-{key}", os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def clean_stale(cache: Path, held: str | None = None) -> list[Path]:
    """Remove the ``.build-*`` and ``.trash-*`` folders that killed builds left; returns those removed.

    A folder is debris when no process holds its entry's lock (``held`` is
    the entry whose lock the caller holds: its folders are debris too).
    """
    removed = []
    for folder in cache.iterdir():
        prefix = next((p for p in (".build-", ".trash-") if folder.name.startswith(p)), None)
        if prefix is None or not folder.is_dir():
            continue
        key = folder.name[len(prefix):].rsplit("-", 1)[0]      # <name>-<digest>; mkdtemp's random tail has no '-'
        if key == held or _owner_gone(cache, key, folder):
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


def discard(cache: Path, folder: Path, key: str, reason: str) -> None:
    """Move a failed entry out of the way (renamed, then removed) and warn that it will be rebuilt."""
    warnings.warn(f"modelgen: the cached build {folder} is not usable ({reason}); rebuilding it",
                  RuntimeWarning, stacklevel=4)
    trash = Path(tempfile.mkdtemp(dir=cache, prefix=f".trash-{key}-"))
    os.rename(folder, trash / "entry")
    shutil.rmtree(trash, ignore_errors=True)


def atomic_write(path: Path, data: bytes, mode: int = 0o644) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename: a reader sees the old file or the new one."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, mode)      # mkstemp makes 0600 files
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
