"""Runs on a Dask cluster: connecting, the model a task carries (name, generated sources, content hash), chunks as tasks.

A worker needs modelgen and a C compiler, nothing else: a compiled model
travels as its generated C sources and their SHA-256; the worker writes
them into its own cache (``MODELGEN_CACHE``, read when the task runs),
checks the hash, and compiles once through the content-addressed build of
:mod:`modelgen.codegen.build`. Everything here that touches ``distributed``
imports it when called: the rest of modelgen does not need it.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import threading
import uuid
from contextlib import contextmanager
from pathlib import Path

from ..codegen.cache import hash_sources
from ..errors import BuildError, ParameterError
from ..linear.system import LinearSystem
from ..symbolic.registry import MODELS
from .backends import Backend, load, numpy_model

__all__ = ["CONNECT_TIMEOUT", "ModelRef", "model_ref", "connect", "local_cluster", "kept_environment", "nanny_variables", "run_chunks", "sources_digest"]

#: How long :func:`connect` waits for a scheduler to answer, s.
CONNECT_TIMEOUT = 10.0


def _require(what):
    try:
        import distributed
    except ImportError:
        raise ImportError(f"{what} needs Dask's `distributed`: pip install 'modelgen[distributed]'") from None
    return distributed


def connect(address: str, timeout: float = CONNECT_TIMEOUT):
    """A :class:`distributed.Client` of the scheduler at ``address`` (``tcp://host:8786``), or a clear error.

    Raises
    ------
    ParameterError
        If ``address`` is not an address, or no scheduler answers there
        within ``timeout`` seconds.
    ImportError
        Without ``distributed`` (the ``modelgen[distributed]`` extra).
    """
    distributed = _require("connecting to a scheduler")
    if not isinstance(address, str) or not address.strip():
        raise ParameterError(f"`scheduler` must be an address such as tcp://host:8786 (got {address!r})")
    try:
        return distributed.Client(address, timeout=timeout, set_as_default=False)
    except ValueError as exc:
        raise ParameterError(f"`scheduler` {address!r} is not a scheduler address: {exc}") from None
    except (OSError, TimeoutError):
        raise ParameterError(f"no Dask scheduler answered at {address!r} within {timeout:g} s: start one with "
                             f"`dask scheduler` and workers with `dask worker {address}`") from None


def local_cluster(workers: int, threads: int = 1):
    """A :class:`distributed.LocalCluster` of ``workers`` processes of ``threads`` threads, no dashboard, and its client.

    Returns ``(cluster, client)``; close the client, then the cluster. The workers get Dask's one-thread BLAS
    settings; this process gets back the variables their nannies set in its environment when they started
    (:func:`kept_environment`). A nanny that later restarts a worker that died sets them again: a caller that
    cares keeps the cluster's whole life inside ``kept_environment()``, as ``modelgen sweep --local-cluster`` does.
    """
    distributed = _require("a local cluster")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"`workers` of a local cluster must be a positive integer (got {workers!r})")
    with kept_environment():
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=threads, processes=True,
                                           dashboard_address=None)
    return cluster, distributed.Client(cluster, set_as_default=False)


def nanny_variables() -> tuple:
    """The environment variables a Dask cluster sets in the process that starts it: the names of its nannies'
    ``distributed.nanny.pre-spawn-environ`` (``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``,
    ``MALLOC_TRIM_THRESHOLD_`` by default), ``PYTHONHASHSEED``, and ``__DASK_PARENT_PID`` (which lets its
    workers set their process titles)."""
    try:
        import dask
        configured = dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {}
    except ImportError:                  # no Dask, no nanny: only the names it would add
        configured = {}
    return tuple(sorted(set(configured) | {"PYTHONHASHSEED", "__DASK_PARENT_PID"}))


@contextmanager
def kept_environment(names=None):
    """Give this process back the environment variables ``names`` after the block, each as it was before (set to
    its value, or unset); by default :func:`nanny_variables`. Other variables, and what the block does to them,
    are left alone.

    A Dask nanny sets those variables in the environment of the process that starts it, so that its worker
    processes inherit them. The workers keep them; without this, every process the caller starts afterwards
    (the report's workers, a spawned pool) would too, and run its BLAS on one thread, whose sums round
    differently from the caller's at about 1e-12. The nanny sets them from Dask's own thread: a worker
    restarted by another cluster of this process while the block ends can leave them set.
    """
    names = nanny_variables() if names is None else tuple(names)
    before = {name: os.environ.get(name) for name in names}
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            elif os.environ.get(name) != value:
                os.environ[name] = value


def sources_digest(files: dict) -> str:
    """SHA-256 of a model's generated sources ``{file name: bytes}``, in name order."""
    h = hashlib.sha256()
    hash_sources(h, files)
    return h.hexdigest()


def _read_sources(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


class ModelRef:
    """What a task carries to rebuild the model on a worker: its registered name, and its sources if compiled.

    Attributes
    ----------
    backend : {'c', 'numpy'}
    name : str or None
        The registered name (``None``: ``obj`` is the model itself, pickled).
    sources : dict of str to bytes or None
        The compiled model's generated files, and ``digest`` their SHA-256.
    """

    def __init__(self, backend, name=None, sources=None, obj=None):
        self.backend, self.name, self.sources, self.obj = backend, name, sources, obj
        self.digest = sources_digest(sources) if sources else None
        self.key = f"{backend}:{name}:{self.digest}" if name else None

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_backend"}

    def resolve(self):
        """The backend on this process, built once per process (per object for an unregistered model)."""
        with _LOCK:
            if self.key is None:
                if getattr(self, "_backend", None) is None:
                    self._backend = _plain(self.obj)
                return self._backend
            if self.key not in _RESOLVED:
                _RESOLVED[self.key] = self._build()
            return _RESOLVED[self.key]

    def _build(self):
        if self.backend == "numpy":
            return numpy_model(self.name)
        if not self.sources:
            return load(self.name, verbose=False)
        cache = os.environ.get("MODELGEN_CACHE")
        root = Path(cache) if cache else Path(tempfile.gettempdir()) / f"modelgen-{os.getuid()}"
        source_dir = _materialise(root / "sources", self.name, self.sources, self.digest)
        return load(self.name, verbose=False, source_dir=source_dir, cache_dir=cache or None, verbatim=True)


_LOCK = threading.Lock()
_RESOLVED: dict = {}


def _plain(obj):
    from .linear import LinearModel
    return LinearModel(obj) if isinstance(obj, LinearSystem) else numpy_model(obj)


def _materialise(root: Path, name: str, files: dict, digest: str) -> Path:
    """``root/<name>-<digest>``, holding ``<name>/`` with ``files``, written atomically and its hash checked.

    A folder that is there but does not hash to ``digest`` (a write cut
    short by hand, a disk fault) is moved aside and written again.
    """
    target = root / f"{name}-{digest[:16]}"
    if target.is_dir():
        if sources_digest(_read_sources(target / name)) == digest:
            return target
        os.rename(target, root / f".corrupt-{target.name}-{uuid.uuid4().hex[:8]}")
    root.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(dir=root, prefix=f".tmp-{name}-"))
    try:
        (work / name).mkdir()
        for fname, data in files.items():
            (work / name / fname).write_bytes(data)
        try:
            os.rename(work, target)
        except OSError:
            if not target.is_dir():          # not a concurrent writer that won the race
                raise
            shutil.rmtree(work, ignore_errors=True)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    if sources_digest(_read_sources(target / name)) != digest:
        raise BuildError(f"the generated sources of {name!r} in {target} do not match their hash {digest[:16]}")
    return target


def model_ref(model: Backend) -> ModelRef:
    """The :class:`ModelRef` of a loaded backend: a compiled one's name and the generated sources it was compiled
    from (a model of the user's own as well as a registered one: the workers compile exactly what runs here);
    a numpy one's registered name, or the model itself."""
    if model.backend == "c":
        sources = getattr(getattr(model, "extension", None), "sources", None)
        return ModelRef("c", model.name, dict(sources) if sources else None)
    source = getattr(model, "model", None)
    if source is not None and model.name in MODELS and source is MODELS[model.name]():
        return ModelRef("numpy", model.name)
    return ModelRef(model.backend, obj=source if source is not None else getattr(model, "plant", None))


def _hold(job):
    return job


def run_chunks(client, task, job, chunks, on_done) -> None:
    """Run ``task(job, indices)`` for every chunk of run indices on ``client``'s cluster; ``on_done(indices, out)``.

    The job travels once, as the result of a task of its own (recomputed
    if the worker holding it dies); each chunk is one task that carries
    its run indices. A worker lost mid-sweep takes its running tasks with
    it; the scheduler runs them again elsewhere (up to
    ``distributed.scheduler.allowed-failures`` times). ``on_done`` is called
    once per finished task, with the task's result or, if it failed for
    good, the exception; the caller keeps the first result of each run.
    """
    distributed = _require("a sweep on a cluster")
    token = uuid.uuid4().hex[:12]
    held = client.submit(_hold, job, key=f"modelgen-sweep-job-{token}", pure=False)
    keys = [f"modelgen-sweep-chunk-{token}-{k}" for k in range(len(chunks))]
    futures = dict(zip(client.map(task, [held] * len(chunks), chunks, key=keys, pure=False), chunks))
    try:
        for future, result in distributed.as_completed(futures, loop=client.loop, with_results=True,
                                                             raise_errors=False):
            if future.status == "error":     # (type, exception, traceback): the task's exception is handed over
                exc = result[1] if isinstance(result, tuple) and len(result) == 3 else result
                result = exc if isinstance(exc, BaseException) else RuntimeError(f"the task failed: {result!r}")
            on_done(futures.pop(future), result)
            future.release()
    finally:
        for future in futures:
            future.cancel()
        held.release()
