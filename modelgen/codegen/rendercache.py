"""The render cache: the rendering of each registered model, keyed by a hash of what it depends on and verified before reuse."""

from __future__ import annotations

import hashlib
import importlib.metadata
import inspect
import json
import re
import warnings
from functools import lru_cache
from pathlib import Path

from ..symbolic.registry import MODELS, RegisteredFactory, model_factory
from . import cache
from .paths import PACKAGE, TEMPLATES

__all__ = ["render_key", "rendered", "model_rendering", "package_sources"]

# What the rendering of a registered model depends on, besides the templates: these modules and,
# transitively, every module of the package they import.
_RENDER_ROOTS = ("modelgen.symbolic.registry", "modelgen.codegen.render")


def _module_file(module: str) -> Path | None:
    parts = module.split(".")
    if parts[0] != "modelgen":
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for candidate in (base / "__init__.py", base.with_suffix(".py")):
        if candidate.is_file():
            return candidate
    return None


def _imported(path: Path, module: str) -> frozenset:
    """The modules ``path`` (the module ``module``) imports, in-function imports included."""
    st = path.stat()
    return _parse_imports(path, module, st.st_mtime_ns, st.st_size)


# An import statement at the start of a line, in a function or not: ``import a.b as c, d``,
# ``from ..x import y``, ``from . import (y,\n z)``. A line of a docstring that reads like one only adds a
# file to the hash; reading the statements this way takes a millisecond where ``ast.parse`` of the
# modules took a third of a second of every load.
_IMPORT = re.compile(r"^[ \t]*(?:from[ \t]+(?P<dots>\.*)(?P<source>[\w.]*)[ \t]+import[ \t]+"
                     r"(?P<names>\([^)]*\)|[^\n#;]*)|import[ \t]+(?P<modules>[^\n#;]*))", re.MULTILINE)


def _names(text: str) -> list[str]:
    return [part.split()[0] for part in text.strip("() \t\n").replace("\n", " ").split(",") if part.split()]


@lru_cache(maxsize=256)
def _parse_imports(path: Path, module: str, mtime_ns: int, size: int) -> frozenset:
    # keyed by the file's modification time and size: read again only when the file changes
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for match in _IMPORT.finditer(path.read_text(encoding="utf-8")):
        if match["modules"] is not None:
            found.update(_names(match["modules"]))
            continue
        level, source = len(match["dots"]), match["source"]
        if level:
            parts = package.split(".")
            base = ".".join(parts[:len(parts) - level + 1])
            source = f"{base}.{source}" if source else base
        found.add(source)
        found.update(f"{source}.{name}" for name in _names(match["names"]))   # `from . import x` imports x
    return frozenset(found)


def _rendering_sources() -> list[Path]:
    """The package's source files a rendering depends on, found from their imports (nothing is imported)."""
    return package_sources(_RENDER_ROOTS)


def package_sources(roots) -> list[Path]:
    """The source files of the package's modules ``roots`` and, transitively, of every package module they
    import (in-function imports included), found by reading the files: nothing is imported."""
    seen: dict = {}
    todo = list(roots)
    while todo:
        parts = todo.pop().split(".")
        for i in range(1, len(parts) + 1):           # a module's packages run their __init__ first
            module = ".".join(parts[:i])
            if module not in seen:
                seen[module] = _module_file(module)
                if seen[module] is not None:
                    todo.extend(_imported(seen[module], module))
    return sorted({path for path in seen.values() if path is not None})


def _sympy_version() -> str:
    try:
        return importlib.metadata.version("sympy")
    except importlib.metadata.PackageNotFoundError:
        import sympy
        return sympy.__version__


def render_key(name: str, templates: Path | str = TEMPLATES) -> str | None:
    """A hash of everything the rendering of the registered model ``name`` depends on, computed without sympy.

    The templates, the package modules that the model registry and the
    renderer import (found by reading their imports), the file of the
    model's factory when it is not part of the package, and the sympy
    version. ``None`` when the factory's source file cannot be found (a
    model defined interactively): such a rendering is never cached.
    """
    h = hashlib.sha256(f"render\0{name}\0sympy {_sympy_version()}\0".encode())
    files = [(f"templates/{p.name}", p) for p in sorted(Path(templates).glob("*.j2"))]
    files += [(p.relative_to(PACKAGE).as_posix(), p) for p in _rendering_sources()]
    factory = model_factory(name)
    if not isinstance(factory, RegisteredFactory):      # a registered one's module is among the sources already
        try:
            factory_file = Path(inspect.getsourcefile(inspect.unwrap(factory)) or "")
        except TypeError:
            return None
        if not factory_file.is_file():
            return None
        if PACKAGE.resolve() not in factory_file.resolve().parents:
            files.append((f"factory:{factory_file}", factory_file))
    for label, path in files:
        data = path.read_bytes()
        h.update(f"{label}\0{len(data)}\0".encode() + data)
    return h.hexdigest()[:20]


def _files_digest(files: dict) -> str:
    return hashlib.sha256(json.dumps(files, sort_keys=True).encode()).hexdigest()


def _read_rendering(path: Path, key: str) -> dict | None:
    """The files of a render-cache entry, or ``None`` (with a warning) when it fails verification."""
    try:
        record = json.loads(cache.read_regular(path))
        files = record["files"]
        if record.get("key") == key and isinstance(files, dict) and record.get("sha256") == _files_digest(files):
            return files
        reason = "its content does not match its recorded sha256"
    except (cache.CacheError, OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        reason = f"it cannot be read ({type(exc).__name__})"
    warnings.warn(f"modelgen: the cached rendering {path} is not usable ({reason}); rendering again",
                  RuntimeWarning, stacklevel=4)
    return None


def rendered(name: str, templates: Path | str = TEMPLATES, cache_dir: Path | str | None = None) -> dict:
    """``render`` of the registered model ``name``, reused from the cache while nothing it depends on changed.

    Deriving the model and its Jacobian in sympy takes seconds; the cache key
    (:func:`render_key`) hashes what the rendering depends on, so an edit of
    any of it re-renders. A cached rendering carries the sha256 of its
    content and is checked before use. A cache that cannot be written only
    means the rendering is not kept.
    """
    key = render_key(name, templates)
    root, _ = cache.resolve(cache_dir)
    path = root / f"render-{name}-{key}.json"
    if key is not None and path.is_file():
        files = _read_rendering(path, key)
        if files is not None:
            return files
    from .render import render          # jinja2 and sympy, only when there is something to render

    files = render(model_factory(name)(), templates)
    if key is not None:
        record = {"format": 1, "name": name, "key": key, "sha256": _files_digest(files), "files": files}
        try:
            root.mkdir(parents=True, exist_ok=True, mode=0o700)
            cache.atomic_write(path, json.dumps(record, sort_keys=True).encode())
        except OSError:
            pass
    return files


# What the rendering of a registered model's sensitivity model depends on, besides its names: the
# sensitivity model's construction, the registry's models and the renderer (and what they import).
_SENSITIVITY_RENDER_ROOTS = ("modelgen.symbolic.sensitivity", "modelgen.symbolic.registry", "modelgen.codegen.render",
                             "modelgen.codegen.rendercache")


def model_rendering(model, templates: Path | str = TEMPLATES) -> dict:
    """``render`` of the :class:`~modelgen.symbolic.model.Model` ``model``, from a cache where one applies.

    The very object a registered model's factory returns is rendered as that
    model (:func:`rendered`); the
    :class:`~modelgen.symbolic.sensitivity.SensitivityModel` of such an
    object is reused from the derivation cache (:mod:`~modelgen.codegen.derived`,
    keyed by the code that makes and renders it, the base's :func:`render_key`
    (the templates, outside the package, and the sympy version among it), its
    name and the parameters and outputs). Any other model is rendered.
    """
    if Path(templates) == Path(TEMPLATES):
        if _is_registered(model):
            return rendered(model.name)
        base_key = render_key(model.base.name, templates) if _is_registered_sensitivity(model) else None
        if base_key is not None:
            from .derived import cached
            from .render import render  # jinja2 and sympy, only when there is something to render
            return cached("render-sensitivity", _SENSITIVITY_RENDER_ROOTS, lambda *names: render(model, templates),
                          base_key, model.base.name, tuple(model.sensitivity_parameters),
                          tuple(model.sensitivity_outputs))
    from .render import render          # jinja2 and sympy
    return render(model, templates)


def _is_registered_sensitivity(model) -> bool:
    """Whether ``model`` is the :class:`~modelgen.symbolic.sensitivity.SensitivityModel` of a registered model's
    own object, made by that class itself (not a subclass, whose construction the key would not describe)."""
    from ..symbolic.sensitivity import SensitivityModel
    return type(model) is SensitivityModel and _is_registered(model.base)


def _is_registered(model) -> bool:
    """Whether ``model`` is the very object its registered factory returns (which caches what it made)."""
    factory = MODELS.get(getattr(model, "name", None))
    if factory is None:
        return False
    function = factory.function
    info = getattr(function, "cache_info", None)
    # a factory not called yet did not make this object; one that was is asked again (a cache hit)
    return info is not None and info().currsize > 0 and function() is model
