"""The build: render the templates into ``generated/``, check it is current, and compile it with cffi into a cached extension."""

from __future__ import annotations

import difflib
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..symbolic.registry import MODELS, model_factory
from .paths import GENERATED, TEMPLATES, cache_root, inside_package, installed
from .render import render
from ..errors import BuildError

__all__ = [
    "MODELS",
    "GENERATED",
    "CFLAGS",
    "model_factory",
    "generate",
    "rendered",
    "check",
    "compile_model",
    "load_extension",
    "find_compiler",
    "Extension",
]

#: Compiler flags: optimised, but IEEE arithmetic kept (no -ffast-math), so that
#: the NaN checks of the simulator work and results match the numpy backend.
CFLAGS = ("-O3", "-fPIC", "-std=c99", "-fno-math-errno", "-Wall", "-Wno-unused-variable",
          "-Wno-unused-but-set-variable")


def _cache(cache_dir) -> Path:
    """``cache_dir``, or the default build cache (:func:`modelgen.codegen.paths.cache_root`)."""
    return Path(cache_dir) if cache_dir is not None else cache_root()[0]


def _write_if_changed(path: Path, text: str) -> bool:
    data = text.encode("utf-8")
    if path.exists() and path.read_bytes() == data:
        return False
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)          # atomic: a concurrent reader sees the old file or the new one
    return True


def _render_key(name: str, templates: Path) -> str:
    """Hash of everything a rendering depends on: the templates, the package source and sympy."""
    import sympy
    h = hashlib.sha256(f"{name}\0{sympy.__version__}\0".encode())
    package = Path(__file__).resolve().parent
    for path in sorted(Path(templates).glob("*.j2")) + sorted(package.rglob("*.py")):
        h.update(str(path.name).encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def rendered(name: str, templates: Path | str = TEMPLATES, cache_dir: Path | str | None = None) -> dict:
    """``render`` of the registered model ``name``, reused from the cache while nothing it depends on changed.

    Deriving the model and its Jacobian in sympy takes seconds; the cache key
    hashes the templates and every source file of the package, so any edit
    re-renders.
    """
    path = _cache(cache_dir) / f"render-{name}-{_render_key(name, Path(templates))}.json"
    if path.exists():
        try:
            return json.loads(path.read_text("utf-8"))
        except (OSError, ValueError):
            pass
    files = render(model_factory(name)(), templates)
    _write_if_changed(path, json.dumps(files, sort_keys=True))
    return files


def generate(models=None, directory: Path | str | None = None, templates: Path | str = TEMPLATES,
             cache_dir: Path | str | None = None) -> dict:
    """Render the templates of ``models`` (names or :class:`~modelgen.symbolic.model.Model` objects) into ``directory/<name>/``.

    ``directory`` defaults to the repository's ``generated/`` in a source
    checkout; an installed package has no default and never writes inside
    itself. Returns ``{path: changed}``. Files are written atomically and
    only when their content changes.

    Raises
    ------
    BuildError
        If ``directory`` is missing in an installed package, or lies inside it.
    """
    if directory is None:
        if installed():
            raise BuildError("modelgen is installed, not a source checkout: say where the generated sources go "
                             "(`directory=` here, `--output DIR` on the command line)")
        directory = GENERATED
    if inside_package(directory):
        raise BuildError(f"`directory` {directory} is inside the installed modelgen package; "
                         f"generated sources go to a folder of your own")
    directory = Path(directory)
    written = {}
    for name, files in _renderings(models, templates, cache_dir=cache_dir):
        for fname, text in files.items():
            path = directory / name / fname
            written[path] = _write_if_changed(path, text)
    return written


def _renderings(models, templates, cached=True, cache_dir=None):
    for m in (list(MODELS) if models is None else models):
        if isinstance(m, str):
            factory = model_factory(m)
            yield m, rendered(m, templates, cache_dir) if cached else render(factory(), templates)
        else:
            yield m.name, render(m, templates)


def check(models=None, directory: Path | str = GENERATED, templates: Path | str = TEMPLATES, *,
          cached: bool = False) -> str:
    """Regenerate into a temporary folder and compare with ``directory``.

    Returns a unified diff (empty when ``directory`` is current). Missing
    and stray files of the checked models count as differences. By default
    the models are derived afresh (no render cache), so that the check also
    catches output that is not deterministic; ``cached=True`` reuses the
    render cache, for callers that only need to know that ``directory``
    matches the current templates and models (the report's build stage).
    """
    directory = Path(directory)
    diffs = []
    for name, fresh in _renderings(models, templates, cached=cached):
        folder = directory / name
        on_disk = sorted(p.name for p in folder.iterdir() if p.is_file()) if folder.is_dir() else []
        for fname in sorted(set(fresh) | set(on_disk)):
            old_path = folder / fname
            old = old_path.read_text("utf-8") if old_path.exists() else ""
            new = fresh.get(fname, "")
            if old != new:
                rel = f"{directory.name}/{name}/{fname}"
                diffs.extend(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                                  fromfile=f"a/{rel}" if old_path.exists() else "/dev/null",
                                                  tofile=f"b/{rel}" if fname in fresh else "/dev/null"))
    return "".join(diffs)


# Compilation ---------------------------------------------------------------

def find_compiler() -> list[str]:
    """The C compiler command: ``$CC``, else the one Python was built with, else ``cc``/``gcc``/``clang``.

    Raises
    ------
    BuildError
        If none is installed, saying how to install one.
    """
    candidates = []
    if os.environ.get("CC"):
        candidates.append(os.environ["CC"].split())
    configured = sysconfig.get_config_var("CC")
    if configured:
        candidates.append(configured.split()[:1])
    candidates += [["cc"], ["gcc"], ["clang"]]
    for cmd in candidates:
        if cmd and shutil.which(cmd[0]):
            return [shutil.which(cmd[0])] + cmd[1:]
    raise BuildError(
        "no C compiler found (tried $CC, cc, gcc, clang). Install one, for example "
        "`apt-get install gcc` on Debian/Ubuntu, `dnf install gcc` on Fedora, or "
        "`xcode-select --install` on macOS. Without one, simulate with backend='numpy'.")


def _compiler_identity(cc) -> str:
    return _identity(tuple(cc))


@lru_cache(maxsize=None)
def _identity(cc: tuple) -> str:
    cc = list(cc)
    try:
        proc = subprocess.run(cc + ["--version"], capture_output=True, text=True, timeout=60)
        return proc.stdout.strip().splitlines()[0] if proc.stdout.strip() else " ".join(cc)
    except (OSError, subprocess.TimeoutExpired):
        return " ".join(cc)


def _cdef(header: str) -> str:
    try:
        start = header.index("/* cdef begin */") + len("/* cdef begin */")
        end = header.index("/* cdef end */")
    except ValueError:
        raise BuildError("generated header has no cdef markers; regenerate it with `python -m modelgen build`") from None
    return header[start:end]


@dataclass(frozen=True)
class Extension:
    """A compiled model: the cffi module, its metadata, and whether this call compiled it."""

    name: str
    module: object
    meta: dict
    path: Path
    compiled: bool

    @property
    def ffi(self):
        return self.module.ffi

    @property
    def lib(self):
        return self.module.lib


def _sources(name: str, source_dir: Path) -> dict:
    folder = source_dir / name
    wanted = [f"{name}.h", f"{name}_model.c", f"{name}_simulate.c", f"{name}.json"]
    missing = [f for f in wanted if not (folder / f).exists()]
    if missing:
        raise BuildError(f"generated sources of {name!r} missing in {folder}: {', '.join(missing)} "
                         f"(run `python -m modelgen build`)")
    return {f: (folder / f).read_bytes() for f in wanted}


def _digest(name, sources, cc, cflags) -> str:
    h = hashlib.sha256()
    for key in sorted(sources):
        h.update(key.encode() + b"\0" + sources[key] + b"\0")
    import cffi
    for part in (" ".join(cc), _compiler_identity(cc), " ".join(cflags), cffi.__version__,
                 sysconfig.get_config_var("EXT_SUFFIX") or "", sys.version, platform.machine()):
        h.update(part.encode() + b"\0")
    return h.hexdigest()[:16]


def compile_model(name: str, source_dir: Path | str = GENERATED, cache_dir: Path | str | None = None,
                  cflags=CFLAGS, verbose=False) -> tuple[Path, str, bool]:
    """Compile the generated sources of ``name`` with cffi (API mode) unless a cached build matches.

    The cache key is a hash of the sources, the flags and the compiler.
    The build happens in a private folder that is renamed into place, so two
    builds at once both succeed and leave one complete module.

    Returns
    -------
    (folder, module_name, compiled) : the cache folder, the importable module name, and
        whether this call compiled it.

    Raises
    ------
    BuildError
        If there is no compiler, or it fails (the message carries its output).
    """
    source_dir = Path(source_dir)
    cache_dir = _cache(cache_dir)
    sources = _sources(name, source_dir)
    cc = find_compiler()
    digest = _digest(name, sources, cc, cflags)
    module_name = f"_modelgen_{name}_{digest}"
    target = cache_dir / f"{name}-{digest}"
    if (target / "COMPLETE").exists():
        return target, module_name, False
    cache_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(dir=cache_dir, prefix=f".build-{name}-"))
    try:
        for fname, data in sources.items():
            (work / fname).write_bytes(data)
        import cffi
        ffi = cffi.FFI()
        ffi.cdef(_cdef(sources[f"{name}.h"].decode()))
        module_c = work / f"{module_name}.c"
        from cffi import recompiler
        recompiler.make_c_source(ffi, module_name, f'#include "{name}.h"\n', str(module_c), verbose=False)
        ext = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
        include = sysconfig.get_paths()["include"]
        cmd = cc + list(cflags) + ["-shared", f"-I{include}", f"-I{work}", str(module_c),
                                   str(work / f"{name}_model.c"), str(work / f"{name}_simulate.c"),
                                   "-o", str(work / f"{module_name}{ext}"), "-lm"]
        if sys.platform == "darwin":
            cmd[1:1] = ["-undefined", "dynamic_lookup"]
        if verbose:
            print("modelgen: " + " ".join(cmd), file=sys.stderr)
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as exc:
            raise BuildError(f"cannot run the C compiler {cc[0]}: {exc}") from None
        if proc.returncode != 0:
            raise BuildError(f"compiling {name} failed (exit status {proc.returncode}):\n"
                             f"$ {' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
        (work / "COMPLETE").write_text(json.dumps({"cflags": list(cflags), "compiler": _compiler_identity(cc)}))
        try:
            os.rename(work, target)
        except OSError:
            if not (target / "COMPLETE").exists():   # not a concurrent build that won the race
                raise
            shutil.rmtree(work, ignore_errors=True)
            return target, module_name, False
        return target, module_name, True
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


_LOADED: dict = {}


def load_extension(name: str, source_dir: Path | str = GENERATED, cache_dir: Path | str | None = None,
                   cflags=CFLAGS, verbose=True) -> Extension:
    """Import the compiled model ``name``, generating and compiling it first when needed.

    Generates ``source_dir/<name>`` if it does not exist (a model that is not
    checked in); compiles when no cached build matches the sources, saying so
    on stderr when ``verbose``.
    """
    source_dir = Path(source_dir)
    cache_dir = _cache(cache_dir)
    if not (source_dir / name / f"{name}.json").exists():
        if inside_package(source_dir):       # an installed package is read-only: render into the cache
            source_dir = cache_dir / "generated"
        if verbose:
            print(f"modelgen: generating C for {name} into {source_dir / name}", file=sys.stderr)
        generate([name], source_dir, cache_dir=cache_dir)
    sources = _sources(name, source_dir)
    digest = _digest(name, sources, find_compiler(), cflags)
    key = (name, digest)
    if key in _LOADED:
        return _LOADED[key]
    if verbose and not (cache_dir / f"{name}-{digest}" / "COMPLETE").exists():
        print(f"modelgen: compiling {name} (first use; cached in {cache_dir})", file=sys.stderr)
    folder, module_name, compiled = compile_model(name, source_dir, cache_dir, cflags)
    ext = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    path = folder / f"{module_name}{ext}"
    if module_name in sys.modules:
        module = sys.modules[module_name]
    else:
        loader = importlib.machinery.ExtensionFileLoader(module_name, str(path))
        spec = importlib.util.spec_from_file_location(module_name, str(path), loader=loader)
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
        sys.modules[module_name] = module
    meta = json.loads(sources[f"{name}.json"])
    extension = Extension(name, module, meta, path, compiled)
    _LOADED[key] = extension
    return extension
