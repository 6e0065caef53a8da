"""The build: render the templates into ``generated/``, check it is current, and compile it with cffi into a verified cache."""

from __future__ import annotations

import difflib
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from ..errors import BuildError
from ..symbolic.registry import MODELS, model_factory
from . import cache
from .paths import GENERATED, TEMPLATES, inside_package, installed
from .rendercache import model_rendering, rendered

__all__ = [
    "MODELS",
    "GENERATED",
    "CFLAGS",
    "run_compiler",
    "model_factory",
    "generate",
    "check",
    "compile_model",
    "load_extension",
    "find_compiler",
    "Extension",
    "build",
    "model_sources",
]

#: Compiler flags: optimised, but IEEE arithmetic kept (no -ffast-math), so that
#: the NaN checks of the simulator work and results match the numpy backend; no fused multiply-adds
#: (-ffp-contract=off), so that the batch kernel's vector code computes what the scalar loop does;
#: -fno-trapping-math lets the compiler evaluate both arms of a switching law's conditional and select,
#: which is what vectorises the kernel's lane loops (no value changes: it only stops treating
#: floating-point exceptions as observable, and nothing reads their flags).
CFLAGS = ("-O3", "-fPIC", "-std=c99", "-fno-math-errno", "-fno-trapping-math", "-ffp-contract=off", "-Wall",
          "-Werror=implicit-function-declaration", "-Wno-unused-variable", "-Wno-unused-but-set-variable")

_EXT = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
# The first bytes of a shared library, by platform; a "compiler" that writes anything else is not one.
_LIBRARY_MAGIC = {"linux": (b"\x7fELF",), "darwin": (b"\xcf\xfa\xed\xfe", b"\xce\xfa\xed\xfe", b"\xca\xfe\xba\xbe"),
                  "win32": (b"MZ",)}
_INSTALL_HINT = ("Install one, for example `apt-get install gcc` on Debian/Ubuntu, `dnf install gcc` on Fedora, or "
                 "`xcode-select --install` on macOS. Without one, simulate with backend='numpy'.")


def _write_if_changed(path: Path, text: str) -> bool:
    data = text.encode("utf-8")
    try:
        if path.is_file() and not path.is_symlink() and path.read_bytes() == data:
            if path.stat().st_mode & 0o777 != 0o644:
                path.chmod(0o644)          # files written before modes were kept (mkstemp makes 0600)
            return False
        path.parent.mkdir(parents=True, exist_ok=True)
        cache.atomic_write(path, data)     # a concurrent reader sees the old file or the new one; mode 0644
    except OSError as exc:
        raise BuildError(f"cannot write {path}: {exc.strerror or exc}") from None
    return True


# generated/ -------------------------------------------------------------------

def generate(models=None, directory: Path | str | None = None, templates: Path | str = TEMPLATES,
             cache_dir: Path | str | None = None) -> dict:
    """Render the templates of ``models`` (names or :class:`~modelgen.symbolic.model.Model` objects) into ``directory/<name>/``.

    ``directory`` defaults to the repository's ``generated/`` in a source
    checkout; an installed package has no default and never writes inside
    itself. Returns ``{path: changed}``. Files are written atomically, with
    mode 0644, and only when their bytes change (so CRLF or damaged files are
    rewritten).

    Raises
    ------
    BuildError
        If ``directory`` is missing in an installed package, or lies inside
        it, or is generated/ for a model that is not registered, or a file
        cannot be written.
    """
    if directory is None:
        if installed():
            raise BuildError("modelgen is installed, not a source checkout: say where the generated sources go "
                             "(`directory=` here, `--output DIR` on the command line)")
        directory = GENERATED
    models = None if models is None else list(models)
    own = [getattr(m, "name", repr(m)) for m in models or [] if not isinstance(m, str) and
           getattr(m, "name", None) not in MODELS]
    if own and Path(directory).resolve() == GENERATED.resolve():
        raise BuildError(f"{', '.join(map(repr, own))}: not a registered model, and generated/ holds the registered "
                         f"models' sources only (a folder of another there makes `build --check` and `reproduce` "
                         f"fail): say where its sources go (`out=` here, `--out DIR` on the command line)")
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
        if isinstance(m, str) and cached:
            model_factory(m)
            yield m, rendered(m, templates, cache_dir)
            continue
        from .render import render          # jinja2 and sympy: imported only when a model is rendered
        if isinstance(m, str):
            yield m, render(model_factory(m)(), templates)
        else:
            yield m.name, render(m, templates)


def _compare(rel: str, old: bytes | None, new: str | None, problems: list, diffs: list) -> None:
    """Compare one file on disk (``old``, ``None`` if absent) with its fresh rendering (``new``, ``None`` if stray)."""
    if new is not None and old == new.encode("utf-8"):
        return
    if old is None:
        diffs.extend(difflib.unified_diff([], new.splitlines(True), fromfile="/dev/null", tofile=f"b/{rel}"))
        return
    try:
        text = old.decode("utf-8")
    except UnicodeDecodeError as exc:
        problems.append(f"{rel}: not UTF-8 (byte 0x{old[exc.start]:02x} at offset {exc.start})")
        return
    if new is None:
        problems.append(f"{rel}: stray {'empty ' if not old else ''}file, not generated by modelgen; remove it")
        diffs.extend(difflib.unified_diff(text.splitlines(True), [], fromfile=f"a/{rel}", tofile="/dev/null"))
        return
    if "\r" in text:
        problems.append(f"{rel}: CRLF line endings (generated files have LF; check git's core.autocrlf)")
        text = text.replace("\r\n", "\n")
        if text == new:
            return
    diffs.extend(difflib.unified_diff(text.splitlines(True), new.splitlines(True), fromfile=f"a/{rel}",
                                      tofile=f"b/{rel}"))


def check(models=None, directory: Path | str = GENERATED, templates: Path | str = TEMPLATES, *,
          cached: bool = False) -> str:
    """Regenerate in memory and compare, byte for byte, with ``directory``.

    Returns a report, empty when ``directory`` is current: one line per
    problem that a diff cannot show (CRLF line endings, bytes that are not
    UTF-8, stray files, empty ones included, and, when all models are
    checked, stray entries beside the model folders), then a unified diff.
    By default the models are derived afresh (no render cache), so that the
    check also catches output that is not deterministic; ``cached=True``
    reuses the render cache, for callers that only need to know that
    ``directory`` matches the current templates and models (the report's
    build stage).

    Raises
    ------
    BuildError
        If ``directory`` cannot be read.
    """
    directory = Path(directory)
    problems, diffs = [], []
    try:
        for name, fresh in _renderings(models, templates, cached=cached):
            folder = directory / name
            on_disk = {p.name: p for p in folder.iterdir()} if folder.is_dir() else {}
            for fname in sorted(set(fresh) | set(on_disk)):
                rel = f"{directory.name}/{name}/{fname}"
                path = on_disk.get(fname)
                if path is not None and (path.is_symlink() or not path.is_file()):
                    problems.append(f"{rel}: not a regular file")
                    continue
                _compare(rel, path.read_bytes() if path is not None else None, fresh.get(fname), problems, diffs)
        if models is None and directory.is_dir():
            for path in sorted(directory.iterdir()):
                if path.name not in MODELS:
                    problems.append(f"{directory.name}/{path.name}: stray {'folder' if path.is_dir() else 'file'}, "
                                    f"not a registered model; remove it")
    except OSError as exc:
        raise BuildError(f"cannot read {directory}: {exc.strerror or exc}") from None
    return "".join(f"{line}\n" for line in problems) + "".join(diffs)


# Compilation ------------------------------------------------------------------

def find_compiler() -> list[str]:
    """The C compiler command: ``$CC`` when set, else the one Python was built with, else ``cc``/``gcc``/``clang``.

    Raises
    ------
    BuildError
        If ``$CC`` is set but not a command, or no compiler is installed,
        saying how to install one.
    """
    chosen = os.environ.get("CC", "").strip()
    if chosen:
        try:
            cmd = shlex.split(chosen)
        except ValueError as exc:
            raise BuildError(f"$CC ({chosen!r}) cannot be split into a command: {exc}") from None
        found = shutil.which(cmd[0]) if cmd else None
        if not found:
            raise BuildError(f"$CC is {chosen!r}, which is not a command found on PATH; set CC to a C compiler "
                             f"or unset it. {_INSTALL_HINT}")
        return [found] + cmd[1:]
    candidates = []
    configured = sysconfig.get_config_var("CC")
    if configured:
        candidates.append(configured.split()[:1])
    candidates += [["cc"], ["gcc"], ["clang"]]
    for cmd in candidates:
        if cmd and shutil.which(cmd[0]):
            return [shutil.which(cmd[0])] + cmd[1:]
    raise BuildError(f"no C compiler found (tried $CC, cc, gcc, clang). {_INSTALL_HINT}")


@lru_cache(maxsize=None)
def _identity(cc: tuple) -> str:
    try:
        proc = subprocess.run(list(cc) + ["--version"], capture_output=True, text=True, timeout=60)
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
    """A compiled model: the cffi module, its metadata, whether this call compiled it, and the generated sources
    (``{file name: bytes}``) it was compiled from, which a cluster's workers compile again
    (:func:`~modelgen.simulation.cluster.model_ref`)."""

    name: str
    module: object
    meta: dict
    path: Path
    compiled: bool
    sources: dict = field(default=None, repr=False, compare=False)

    @property
    def ffi(self):
        return self.module.ffi

    @property
    def lib(self):
        return self.module.lib


def _wanted(name: str) -> list[str]:
    return [f"{name}.h", f"{name}_model.c", f"{name}_simulate.c", f"{name}_lanes.c", f"{name}.json"]


def _read_sources(name: str, source_dir: Path) -> dict | None:
    """The generated files of ``name`` in ``source_dir`` as bytes, or ``None`` if any is missing."""
    folder = source_dir / name
    try:
        return {f: (folder / f).read_bytes() for f in _wanted(name)}
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise BuildError(f"cannot read the generated sources in {folder}: {exc.strerror or exc}") from None


def _sources(name: str, source_dir: Path) -> dict:
    sources = _read_sources(name, source_dir)
    if sources is None:
        missing = [f for f in _wanted(name) if not (source_dir / name / f).exists()]
        raise BuildError(f"generated sources of {name!r} missing in {source_dir / name}: {', '.join(missing)} "
                         f"(run `python -m modelgen build`)")
    return sources


def _digest(name, sources, cc, cflags) -> str:
    h = hashlib.sha256()
    cache.hash_sources(h, sources)
    import cffi
    for part in (" ".join(cc), _identity(tuple(cc)), " ".join(cflags), cffi.__version__, _EXT, sys.version,
                 platform.machine()):
        h.update(part.encode() + b"\0")
    return h.hexdigest()[:16]


def run_compiler(cmd, cc):
    """``cmd`` (a compiler command of ``cc``, :func:`find_compiler`'s) run, its output captured; a BuildError
    naming the compiler when it cannot be started."""
    try:
        return subprocess.run(cmd, capture_output=True, text=True, errors="replace")
    except OSError as exc:
        raise BuildError(f"cannot run the C compiler {cc[0]}: {exc}") from None


def _compile(name, sources, root: Path, key: str, module_name: str, cc, cflags, show_command) -> dict:
    """Compile in a private ``.build-*`` folder, record every file's hash, and rename it to ``root/key``."""
    work = Path(tempfile.mkdtemp(dir=root, prefix=f".build-{key}-"))
    try:
        for fname, data in sources.items():
            (work / fname).write_bytes(data)
        import cffi
        from cffi import recompiler
        ffi = cffi.FFI()
        ffi.cdef(_cdef(sources[f"{name}.h"].decode()))
        module_c = work / f"{module_name}.c"
        recompiler.make_c_source(ffi, module_name, f'#include "{name}.h"\n', str(module_c), verbose=False)
        library = work / f"{module_name}{_EXT}"
        include = sysconfig.get_paths()["include"]
        units = [module_c] + [work / f"{name}_{part}.c" for part in ("model", "simulate", "lanes")]
        steps = [cc + list(cflags) + ["-c", f"-I{include}", f"-I{work}", str(u), "-o", str(u.with_suffix(".o"))]
                 for u in units]
        link = cc + list(cflags) + ["-shared"] + [str(u.with_suffix(".o")) for u in units] + ["-o", str(library), "-lm"]
        if sys.platform == "darwin":
            link[1:1] = ["-undefined", "dynamic_lookup"]
        if show_command:
            for cmd in steps + [link]:
                print("modelgen: " + " ".join(cmd), file=sys.stderr)
        # the translation units side by side on the cores (the batch kernel's is as large as the model's), then the link
        with ThreadPoolExecutor(max_workers=min(len(steps), os.cpu_count() or 1)) as pool:
            compiled = list(pool.map(lambda cmd: run_compiler(cmd, cc), steps))
        for cmd, proc in zip(steps + [link], compiled + [None]):
            proc = proc if proc is not None else run_compiler(link, cc)
            if proc.returncode != 0:
                raise BuildError(f"compiling {name} failed (exit status {proc.returncode}):\n"
                                 f"$ {' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
        for u in units:                          # the library is what the cache keeps
            u.with_suffix(".o").unlink(missing_ok=True)
        head = library.read_bytes()[:4] if library.is_file() else b""
        magic = _LIBRARY_MAGIC.get(sys.platform)
        if not head or (magic and not head.startswith(magic)):
            what = "wrote no library" if not head else "wrote a file that is not a shared library"
            raise BuildError(f"the C compiler {' '.join(cc)} exited with status 0 but {what} ({library.name}); "
                             f"is it a C compiler? (it comes from $CC when that is set)")
        marker = cache.write_marker(work, name=name, module=module_name, library=library.name,
                                    cflags=list(cflags), compiler=_identity(tuple(cc)))
        os.rename(work, root / key)
        return marker
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise


def _build(name: str, sources: dict, cache_dir, cflags, announce=False, show_command=False):
    """The verified cache entry of ``sources``, compiled first when there is none: ``(folder, module, compiled, marker)``."""
    cc = find_compiler()
    digest = _digest(name, sources, cc, cflags)
    key, module_name = f"{name}-{digest}", f"_modelgen_{name}_{digest}"
    required = [f"{module_name}{_EXT}"]
    root, origin = cache.resolve(cache_dir)
    target = root / key
    try:
        return target, module_name, False, cache.verify(target, required)   # a read-only cache is fine here
    except cache.CacheError:
        pass
    root = cache.writable(cache_dir)
    try:
        with cache.entry_lock(root, key):
            try:                                  # another process may have built it while this one waited
                return target, module_name, False, cache.verify(target, required)
            except cache.CacheError as exc:
                reason = str(exc)
            if target.exists() or target.is_symlink():
                cache.discard(root, target, key, reason)
            cache.clean_stale(root, held=key)
            if announce:
                sys.stdout.flush()           # what was printed before comes first where both go to one place
                print(f"modelgen: compiling {name} (first use; cached in {root})", file=sys.stderr, flush=True)
            marker = _compile(name, sources, root, key, module_name, cc, cflags, show_command)
            return target, module_name, True, marker
    except OSError as exc:
        raise cache.unwritable(root, origin, exc) from None


def compile_model(name: str, source_dir: Path | str = GENERATED, cache_dir: Path | str | None = None,
                  cflags=CFLAGS, verbose=False) -> tuple[Path, str, bool]:
    """Compile the generated sources of ``name`` with cffi (API mode) unless a verified cached build matches.

    The cache key is a hash of the sources, the flags and the compiler; an
    entry is used only when every file matches the sha256 recorded when it
    was built (see :mod:`modelgen.codegen.cache`), and is rebuilt, with a
    warning, when one does not. Concurrent builds of one entry wait for
    each other and all succeed.

    Returns
    -------
    (folder, module_name, compiled) : the cache folder, the importable module name, and
        whether this call compiled it.

    Raises
    ------
    BuildError
        If there is no compiler, it fails (the message carries its output) or
        writes no library, or the cache cannot be written (one line, naming
        ``MODELGEN_CACHE``).
    """
    folder, module_name, compiled, _ = _build(name, _sources(name, Path(source_dir)), cache_dir, cflags,
                                              show_command=verbose)
    return folder, module_name, compiled


def _current_sources(name: str, source_dir, cache_dir, verbose) -> dict:
    """The sources to compile for ``name``: the generated files, unless they are missing or stale.

    For a registered model the files are compared with the rendering of the
    current model and templates (:func:`rendered`); stale files are not
    compiled: the fresh rendering is, with a warning.
    """
    source_dir = Path(source_dir) if source_dir is not None else GENERATED
    on_disk = _read_sources(name, source_dir)
    if name not in MODELS:
        if on_disk is None and not (source_dir / name).exists():      # a typo, most likely: no model, no folder
            try:
                model_factory(name)
            except BuildError as exc:
                raise BuildError(f"{exc}; nor is there a folder of its generated sources at {source_dir / name}") \
                    from None
        return on_disk if on_disk is not None else _sources(name, source_dir)
    fresh = {fname: text.encode("utf-8") for fname, text in rendered(name, cache_dir=cache_dir).items()}
    if on_disk is None:
        if not inside_package(source_dir):       # an installed package is read-only: compile from memory
            if verbose:
                print(f"modelgen: generating C for {name} into {source_dir / name}", file=sys.stderr)
            generate([name], source_dir, cache_dir=cache_dir)
        return fresh
    if on_disk != fresh:
        warnings.warn(f"modelgen: {source_dir / name} does not match the model {name!r} and the templates (it is "
                      f"stale); compiling a fresh rendering instead. Run `python -m modelgen build` to update it.",
                      RuntimeWarning, stacklevel=3)
        return fresh
    return on_disk


# The descriptors libraries were loaded through stay open for the life of the process: the dynamic
# loader remembers a library by the name it was opened under (/proc/self/fd/N) and would hand back the
# old library for a reused descriptor number.
_OPEN_LIBRARIES: list = []


def _import_verified(module_name: str, path: Path, digest: str):
    """Import the extension at ``path`` once its bytes match ``digest``, loading the very file that was hashed."""
    fd = cache.open_verified(path, digest)
    # On Linux, load through the descriptor: a file swapped in after hashing is not the one loaded.
    through_fd = f"/proc/self/fd/{fd}"
    keep = sys.platform.startswith("linux") and os.path.exists(through_fd)
    origin = through_fd if keep else str(path)
    try:
        loader = importlib.machinery.ExtensionFileLoader(module_name, origin)
        spec = importlib.util.spec_from_file_location(module_name, origin, loader=loader)
        module = importlib.util.module_from_spec(spec)
        loader.exec_module(module)
    except BaseException:
        keep = False
        raise
    finally:
        if keep:
            _OPEN_LIBRARIES.append(fd)
        else:
            os.close(fd)
    module.__file__ = str(path)
    return module


_LOADED: dict = {}


# Renderings of Model objects in this process, by identity (the object is kept so its id is not reused).
_RENDERED: dict = {}


def model_sources(model, templates: Path | str = TEMPLATES) -> dict:
    """The generated files of the :class:`~modelgen.symbolic.model.Model` ``model`` as bytes, rendered in memory.

    Rendered once per model object in a process, by
    :func:`~modelgen.codegen.rendercache.model_rendering` (which reuses the
    caches' renderings where it can); nothing is written. The
    compiled library's cache key is a hash of these bytes (which hold every
    expression, parameter default, output and the templates' text) with the
    compiler and its flags, so two models with one name never share a build.

    Raises
    ------
    ValueError
        If the model cannot be emitted as C (see :func:`~modelgen.codegen.render.describe`).
    """
    key = (id(model), str(templates))
    hit = _RENDERED.get(key)
    if hit is None:
        files = model_rendering(model, templates)
        files = {f: text.encode("utf-8") for f, text in files.items()}
        hit = _RENDERED[key] = (model, files)
    return dict(hit[1])


def build(model, out: Path | str | None = None, *, check_only: bool = False,
          templates: Path | str = TEMPLATES) -> dict | str:
    """Write the generated C of ``model`` (a registered name or a Model) into ``out/<name>/``, or check it.

    ``out`` defaults to the checkout's ``generated/`` (see :func:`generate`) for a registered model; a model of
    one's own needs ``out`` (generated/ holds the registered models only).
    Returns ``{path: changed}``; with ``check_only`` nothing is written and
    the report of :func:`check` is returned (empty when ``out`` is current).

    Raises
    ------
    BuildError
        If ``model`` is neither a registered name nor a Model, or a file
        cannot be written or read.
    ValueError
        If the model cannot be emitted as C.
    """
    if not isinstance(model, str) and not (hasattr(model, "rhs") and hasattr(model, "catalogue")):
        raise BuildError(f"`model` must be a registered model name or a modelgen.Model "
                         f"(got {type(model).__name__})")
    if isinstance(model, str):
        model_factory(model)
    if check_only:
        return check([model], GENERATED if out is None else out, templates)
    return generate([model], out, templates)


def load_extension(name, source_dir: Path | str | None = None, cache_dir: Path | str | None = None,
                   cflags=CFLAGS, verbose=True, verbatim=False) -> Extension:
    """Import the compiled model ``name`` (a registered name or a Model), generating and compiling it first when needed.

    A :class:`~modelgen.symbolic.model.Model` is rendered in memory
    (:func:`model_sources`) and compiled into the cache; nothing is written
    to ``generated/``.

    ``source_dir`` defaults to the checked-in ``generated/``. A registered
    model whose generated files are missing is rendered (into
    ``source_dir`` unless that is inside the installed package); one whose
    files no longer match the model and templates is compiled from a fresh
    rendering instead, with a warning, so stale code never runs. Compiles
    when no verified cached build matches, saying so on stderr when
    ``verbose``; the library is hashed again as it is loaded.

    ``verbatim``: compile the files of ``source_dir/name`` as they are, a registered name's too, not compared
    with this process's rendering of it (a cluster's worker compiles the sources its client ran, whose hash it
    has checked; a model of the user's own may share a registered model's name).

    Raises
    ------
    BuildError
        See :func:`compile_model`; also when the cached library changes
        between its verification and its loading.
    """
    if isinstance(name, str) and verbatim:
        if source_dir is None:
            raise BuildError("load_extension(verbatim=True) needs the `source_dir` of the files to compile")
        sources = _read_sources(name, Path(source_dir))
        if sources is None:
            raise BuildError(f"no generated sources of {name!r} in {Path(source_dir) / name} (expected "
                             f"{', '.join(_wanted(name))})")
    elif isinstance(name, str):
        sources = _current_sources(name, source_dir, cache_dir, verbose)
    else:
        sources = model_sources(name)
        name = name.name
    loaded = _LOADED.get((name, _digest(name, sources, find_compiler(), cflags)))
    if loaded is not None:
        return loaded
    folder, module_name, compiled, marker = _build(name, sources, cache_dir, cflags, announce=verbose)
    path = folder / f"{module_name}{_EXT}"
    if module_name in sys.modules:
        module = sys.modules[module_name]
    else:
        try:
            module = _import_verified(module_name, path, marker["artifacts"][path.name])
        except cache.CacheError as exc:
            raise BuildError(f"the cached library {path} changed between its verification and its loading "
                             f"({exc}); load it again to rebuild it") from None
        sys.modules[module_name] = module
    extension = Extension(name, module, json.loads(sources[f"{name}.json"]), path, compiled, sources)
    _LOADED[name, folder.name.rpartition("-")[2]] = extension
    return extension
