"""The derivation cache: results that follow from the package's code alone, kept under a hash of that code and verified before reuse.

Some results take seconds of sympy on every run although they depend on
nothing but the package's sources (the model's derivation, the thesis's
transcription) and a few plain arguments: the cross-check of Appendix C, say.
:func:`cached` keeps such a result on disk beside the build cache, under a
key (:func:`derivation_key`) that hashes the source files of the modules
that compute it and of every package module they import (found by reading
their imports, as the render cache does), the arguments, and the versions of
Python, numpy, scipy and sympy. So an edit of any of that code computes it
afresh. An entry is the pickled result and a record with its sha256 written
after it; the pickle is checked against the record before it is loaded, and
an entry that fails (truncated, changed, record missing or not this key's)
is computed again and replaced, with a warning. A cache that cannot be
written only means the result is not kept. Like the build cache, it is as
trusted as its folder (what is loaded from it is a pickle).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import pickle
import sys
import warnings
from functools import lru_cache
from pathlib import Path

from ..errors import ParameterError
from . import cache
from .paths import PACKAGE
from .rendercache import package_sources

__all__ = ["FORMAT", "derivation_key", "cached", "derived_folder", "installed_version"]

#: The format of an entry; part of every key.
FORMAT = 1

_PLAIN = (type(None), bool, int, float, str)


@lru_cache(maxsize=None)
def installed_version(dist: str) -> str:
    """The installed version of the distribution ``dist`` (``"absent"``), looked up once per process (it takes ms)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "absent"


def _plain(name: str, value):
    if isinstance(value, _PLAIN):
        return value
    if isinstance(value, (tuple, list)):
        return [_plain(name, v) for v in value]
    raise ParameterError(f"`{name}` of a cached derivation must be a number, string, None or a tuple of them "
                         f"(got {type(value).__name__})")


def _is_module(name: str) -> bool:
    base = PACKAGE.joinpath(*name.split(".")[1:])
    return (base / "__init__.py").is_file() or base.with_suffix(".py").is_file()


def derivation_key(name: str, roots, args=(), kwargs=None) -> str:
    """The cache key of the result ``name`` computed by the package modules ``roots`` from ``args``, ``kwargs``.

    Raises
    ------
    ParameterError
        If ``name`` is not a plain word, ``roots`` names no package module, or an argument is not a number,
        string, None or a tuple of them (the key could not describe it exactly).
    """
    if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
        raise ParameterError(f"`name` must be a word of letters, digits, '-' and '_' (got {name!r})")
    roots = tuple(roots)
    if not roots or not all(isinstance(r, str) and r.split(".")[0] == "modelgen" for r in roots):
        raise ParameterError(f"`roots` must name modules of the package, as 'modelgen.thesis.crosscheck' "
                             f"(got {roots!r})")
    plain = {"args": _plain("args", list(args)),
             "kwargs": {k: _plain(k, v) for k, v in sorted(dict(kwargs or {}).items())}}
    h = hashlib.sha256(f"derived {FORMAT}\0{name}\0{json.dumps(plain, sort_keys=True)}\0"
                       f"python {sys.version}\0numpy {installed_version('numpy')}\0scipy {installed_version('scipy')}\0"
                       f"sympy {installed_version('sympy')}\0".encode())
    missing = [r for r in roots if not _is_module(r)]
    if missing:
        raise ParameterError(f"`roots` names no module of the package: {', '.join(missing)}")
    sources = package_sources(roots)
    for path in sources:
        data = path.read_bytes()
        h.update(f"{path.relative_to(PACKAGE).as_posix()}\0{len(data)}\0".encode() + data)
    return h.hexdigest()[:32]


def derived_folder(cache_dir=None) -> Path:
    """The folder of the derivation cache, inside the build cache's (``MODELGEN_CACHE``)."""
    return cache.resolve(cache_dir)[0] / "derived"


def _load(data_path: Path, record_path: Path, key: str):
    """``(True, result)`` from a verified entry, ``(False, None)`` when there is none or it fails (warned)."""
    if not record_path.is_file():
        return False, None
    try:
        return True, pickle.loads(cache.read_recorded(data_path, record_path, format=FORMAT, key=key))
    except cache.CacheError as exc:
        reason = str(exc)
    except (AttributeError, pickle.UnpicklingError, EOFError, ValueError, ImportError) as exc:
        reason = f"it cannot be read ({type(exc).__name__})"
    warnings.warn(f"modelgen: the cached derivation {data_path} is not usable ({reason}); computing it again",
                  RuntimeWarning, stacklevel=3)
    return False, None


def cached(name: str, roots, compute, *args, cache_dir=None, **kwargs):
    """``compute(*args, **kwargs)``, reused from the derivation cache while the code of ``roots`` is unchanged.

    ``compute`` must be a function of the modules ``roots`` (or of modules
    they import) whose result depends only on their code and the arguments,
    and can be pickled. See :func:`derivation_key` for what the key holds
    and the errors for arguments it cannot describe.
    """
    key = derivation_key(name, roots, args, kwargs)
    folder = derived_folder(cache_dir)
    data_path, record_path = folder / f"{name}-{key}.pickle", folder / f"{name}-{key}.json"
    found, result = _load(data_path, record_path, key)
    if found:
        return result
    result = compute(*args, **kwargs)
    try:
        data = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError):
        return result                          # not one a pickle can keep: computed every time
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        cache.write_recorded(data_path, record_path, data, format=FORMAT, name=name, key=key)
    except OSError:
        pass
    return result
