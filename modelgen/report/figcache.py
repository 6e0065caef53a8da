"""The figure cache: each report figure's PNG kept under a hash of its kind, its data and what drawing depends on.

A figure of :func:`modelgen.report.figures.draw` is a function of its kind,
its data, the drawing code (``figures.py`` and every package module it
imports, transitively: ``page.py``'s number format, the vehicles' names,
the frequency responses it may compute), matplotlib and Pillow (their versions) and matplotlib's
settings (the ``matplotlibrc`` files it may read). :func:`figure_key` hashes
all of that, so a warm report whose figures' data did not change copies
their PNGs instead of drawing them again, as the render cache
(:mod:`modelgen.codegen.rendercache`) reuses a rendering. Each entry is the
PNG and a record with its sha256, written after it; the PNG is checked
against the record before it is used, and an entry that fails (truncated,
changed, record missing) is drawn again and replaced. Nothing is cached for
data the key cannot describe (it is then drawn every time).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import warnings
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..codegen import cache
from ..codegen.derived import installed_version

__all__ = ["FORMAT", "figure_key", "fetch", "keep", "figure_folder"]

#: The format of an entry; part of every key.
FORMAT = 1

_HERE = Path(__file__).resolve().parent
#: The module whose code, with all it imports, decides a figure's pixels.
_DRAWING_ROOT = "modelgen.report.figures"


@lru_cache(maxsize=None)
def _drawing_digest() -> str:
    """A hash of the drawing code: ``figures.py`` and the package modules it imports, transitively (read once per
    process: a figure drawn by code edited while the process runs is not what the process imported anyway)."""
    from ..codegen.rendercache import PACKAGE, package_sources
    h = hashlib.sha256()
    for path in package_sources((_DRAWING_ROOT,)):
        data = path.read_bytes()
        label = path.relative_to(PACKAGE).as_posix() if path.is_relative_to(PACKAGE) else str(path)
        h.update(f"{label}\0{len(data)}\0".encode() + data)
    return h.hexdigest()


def _rc_files() -> list[tuple[str, Path]]:
    """Every ``matplotlibrc`` matplotlib may read (``matplotlib_fname``'s candidates and its own defaults), by role.

    Found without importing matplotlib; one that matplotlib would not read only makes the key change more often.
    A candidate that does not exist enters the key as absent, whatever its path (the current folder's, say).
    """
    found = [("the current folder's", Path.cwd() / "matplotlibrc")]
    if os.environ.get("MATPLOTLIBRC"):
        rc = Path(os.environ["MATPLOTLIBRC"]).expanduser()
        found += [("MATPLOTLIBRC", rc), ("MATPLOTLIBRC's folder", rc / "matplotlibrc")]
    if os.environ.get("MPLCONFIGDIR"):
        found.append(("MPLCONFIGDIR", Path(os.environ["MPLCONFIGDIR"]).expanduser() / "matplotlibrc"))
    home = Path(os.path.expanduser("~"))
    config = Path(os.environ.get("XDG_CONFIG_HOME") or home / ".config")
    found += [("the user's", config / "matplotlib" / "matplotlibrc"),
              ("the user's old", home / ".matplotlib" / "matplotlibrc")]
    defaults = _matplotlib_defaults()
    if defaults is not None:
        found.append(("matplotlib's defaults", defaults))
    return found


@lru_cache(maxsize=None)
def _matplotlib_defaults() -> Path | None:
    """matplotlib's own ``mpl-data/matplotlibrc``, found without importing it (once per process)."""
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(list(spec.submodule_search_locations)[0]) / "mpl-data" / "matplotlibrc"


def _settings_digest() -> str:
    """A hash of the drawing code, the matplotlib and Pillow versions and the ``matplotlibrc`` files there are."""
    h = hashlib.sha256(f"figure cache {FORMAT}\0matplotlib {installed_version('matplotlib')}\0"
                       f"pillow {installed_version('pillow')}\0numpy {np.__version__}\0{_drawing_digest()}\0".encode())
    for label, path in _rc_files():
        try:
            data = path.read_bytes() if path.is_file() else None
        except OSError:
            data = b"\0unreadable"
        h.update(f"{label}\0".encode() + (b"\0absent" if data is None else f"{len(data)}\0".encode() + data))
    return h.hexdigest()


class _Opaque(Exception):
    """Data the key cannot describe exactly."""


def _feed(h, value) -> None:
    """Hash ``value`` with its type and structure (the order of a mapping's entries is the legend's: kept)."""
    if value is None or isinstance(value, (bool, int, float, complex)):
        h.update(f"{type(value).__name__}:{value!r}\0".encode())
    elif isinstance(value, str):
        data = value.encode("utf-8")
        h.update(f"str:{len(data)}\0".encode() + data)
    elif isinstance(value, (bytes, bytearray)):
        h.update(f"bytes:{len(value)}\0".encode() + bytes(value))
    elif isinstance(value, os.PathLike):
        _feed(h, os.fspath(value))
    elif isinstance(value, np.generic):
        _feed(h, value.item())
    elif isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise _Opaque
        data = np.ascontiguousarray(value)
        h.update(f"ndarray:{data.dtype.str}:{data.shape}\0".encode() + data.tobytes())
    elif isinstance(value, Mapping):             # a dict, or a result's Columns
        h.update(f"dict:{len(value)}\0".encode())
        for k, v in value.items():
            _feed(h, k)
            _feed(h, v)
    elif isinstance(value, (list, tuple)):
        h.update(f"{type(value).__name__}:{len(value)}\0".encode())
        for v in value:
            _feed(h, v)
    else:
        raise _Opaque


def figure_key(kind: str, data: dict) -> str | None:
    """The cache key of the figure ``kind`` of ``data`` (the keywords of :func:`~modelgen.report.figures.draw`).

    ``None`` when some value is not one the key describes exactly (numbers,
    strings, arrays of numbers, and lists, tuples and mappings of them): that
    figure is not cached.
    """
    h = hashlib.sha256(f"{_settings_digest()}\0{kind}\0".encode())     # the files read afresh: a fraction of a ms
    try:
        _feed(h, dict(data))
    except _Opaque:
        return None
    return h.hexdigest()


def figure_folder(cache_dir=None) -> Path:
    """The folder of the figure cache, inside the build cache's (``MODELGEN_CACHE``)."""
    return cache.resolve(cache_dir)[0] / "figures"


def _entry(key: str, cache_dir) -> tuple[Path, Path]:
    folder = figure_folder(cache_dir)
    return folder / f"{key}.png", folder / f"{key}.json"


def fetch(key: str | None, path, cache_dir=None) -> bool:
    """Write the cached PNG of ``key`` to ``path`` once it matches its recorded sha256; whether there was one.

    An entry that fails the check is left to be replaced by :func:`keep`, with a warning.
    """
    if key is None:
        return False
    png, record = _entry(key, cache_dir)
    if not record.is_file():
        return False
    try:
        Path(path).write_bytes(cache.read_recorded(png, record, format=FORMAT, key=key))
        return True
    except cache.CacheError as exc:
        reason = str(exc)
    except OSError as exc:
        reason = f"it cannot be written out ({type(exc).__name__})"
    warnings.warn(f"modelgen: the cached figure {png} is not usable ({reason}); drawing it again",
                  RuntimeWarning, stacklevel=2)
    return False


def keep(key: str | None, path, cache_dir=None) -> None:
    """Keep the PNG at ``path`` (just drawn) as the entry of ``key``; a cache that cannot be written keeps nothing."""
    if key is None:
        return
    png, record = _entry(key, cache_dir)
    try:
        data = Path(path).read_bytes()
        png.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        cache.write_recorded(png, record, data, format=FORMAT, key=key)
    except OSError:
        pass
