"""Parameter sweeps and Monte Carlo: many runs of one model, each reduced to named metrics, embedded or on a Dask cluster.

The metrics are reductions of a :class:`~modelgen.results.SimulationResult`
to floats: given as ``{name: callable}``, or by name from :data:`METRICS`,
which the later stages fill (``modelgen.thesis.sweep_metrics`` registers
the thesis's five, peak suspension force and J1-J4, as the default).
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ModelgenError, ParameterError
from ..linear.system import LinearSystem
from ..parameters import ParameterSet, accepted_rows
from ..symbolic.registry import MODELS
from ..symbolic.sensitivity import check_sensitivity_parameters
from ..validation import positive_int
from . import cluster
from .backends import as_backend
from .designs import run_table
from .linear import LinearModel
from .problem import initial_state, prepare
from .lanes import LANES, MAX_BLOCKS, MIN_LANES, lane_groups, _run_grouped
from .simulate import METHODS, _Prepared
from .threads import run_tasks

__all__ = ["Reduction", "METRICS", "DEFAULT_METRICS", "register_metrics", "sweep", "STATUS_OK", "MAX_CHUNK",
           "CHUNKS_PER_THREAD", "SignalMetric", "SIGNAL_METRICS", "signal_metric"]

#: The ``status`` of a run that finished and was measured; any other status is the name of the error that stopped it.
STATUS_OK = "ok"
#: The largest chunk the automatic choice makes (runs per task).
MAX_CHUNK = 1000
#: Chunks per thread the automatic choice aims at: enough that a slow worker's last task is a small
#: share of the sweep, few enough that a task's overhead (~10 ms on a busy 2-core machine) is small too.
CHUNKS_PER_THREAD = 16


@dataclass(frozen=True, eq=False)
class Reduction:
    """Named metrics of one run, computed together.

    Attributes
    ----------
    names : tuple of str
        The metrics it gives.
    fn : callable
        ``fn(result)`` (or ``fn(result, params)`` with ``with_params``): a
        float when it gives one metric, else a mapping holding every name.
        ``params`` is the run's ``{parameter: value}``. A function at module
        level of an importable module travels to workers by reference.
    outputs : tuple of str or None
        The model outputs it reads (states and control inputs are always
        recorded); ``None``: every output is recorded.
    with_params : bool
    description : str
    units : dict of str to str
        The unit of each metric that has one (for tables and figures).
    """

    names: tuple
    fn: object
    outputs: tuple | None = None
    with_params: bool = False
    description: str = ""
    units: dict = field(default_factory=dict)

    def __call__(self, result, params) -> dict:
        out = self.fn(result, params) if self.with_params else self.fn(result)
        if isinstance(out, Mapping):
            return {n: float(out[n]) for n in self.names}
        if len(self.names) != 1:
            raise TypeError(f"metrics {self.names} must be returned as a mapping (got {type(out).__name__})")
        return {self.names[0]: float(out)}


@dataclass(frozen=True)
class SignalMetric:
    """One number of one recorded signal (a state, control input or output), for any model: what a metric named
    ``"KIND:NAME"`` measures (``sweep(..., metrics=["peak:z", "rms:acceleration"])``, ``--metric peak:z``).

    ``kind`` is one of :data:`SIGNAL_METRICS`: ``peak`` the largest absolute value over the recorded samples,
    ``rms`` the root mean square over the run by the trapezoid rule, ``final`` the last value. An instance of a
    class at module level of an importable module: it travels to a cluster's workers as it is.
    """

    kind: str
    name: str

    def __call__(self, result) -> float:
        v = np.asarray(result[self.name], dtype=float)
        if self.kind == "peak":
            return float(np.max(np.abs(v)))
        if self.kind == "final":
            return float(v[-1])
        t = np.asarray(result.t, dtype=float)
        span = t[-1] - t[0]
        return float(np.sqrt(np.trapezoid(v * v, t) / span)) if span > 0 else float(abs(v[-1]))


#: The kinds of :class:`SignalMetric`, by the word a metric's name starts with.
SIGNAL_METRICS = {"peak": "largest absolute value", "rms": "root mean square over the run", "final": "last value"}


def signal_metric(name: str):
    """The :class:`Reduction` of a metric named ``"KIND:NAME"`` (:class:`SignalMetric`), or ``None`` for any other
    name. It reads the signal ``NAME``, which the sweep checks against the model before any run."""
    kind, sep, signal = name.partition(":")
    if not sep or kind not in SIGNAL_METRICS or not signal:
        return None
    return Reduction((name,), SignalMetric(kind, signal), outputs=(signal,), description=f"{SIGNAL_METRICS[kind]} of {signal}")


#: Metrics known by name: ``{name: Reduction}``, filled by :func:`register_metrics` (the later stages).
METRICS: dict = {}
#: The names :func:`sweep` measures when ``metrics`` is not given, in order.
DEFAULT_METRICS: list = []


def register_metrics(reduction: Reduction, *, default: bool = False) -> Reduction:
    """Make the metrics of ``reduction`` known to :func:`sweep` by name (and its default, with ``default``).

    Registering the same function again (a module imported twice) is a no-op.

    Raises
    ------
    ParameterError
        If a name is already taken by another function.
    """
    if not isinstance(reduction, Reduction):
        raise ParameterError(f"`reduction` must be a Reduction (got {type(reduction).__name__})")
    ident = (getattr(reduction.fn, "__module__", None), getattr(reduction.fn, "__qualname__", None))
    for name in reduction.names:
        old = METRICS.get(name)
        if old is not None and (old.fn.__module__, old.fn.__qualname__) != ident:
            raise ParameterError(f"metric {name!r} is already registered by {old.fn.__module__}.{old.fn.__qualname__}")
    for name in reduction.names:
        METRICS[name] = reduction
        if default and name not in DEFAULT_METRICS:
            DEFAULT_METRICS.append(name)
    return reduction


def _reductions(metrics) -> list:
    """``[(Reduction, names kept)]`` for ``metrics``, names in the order asked, each once."""
    if metrics is None:
        if not DEFAULT_METRICS:
            raise ParameterError("no `metrics` given and none registered as the default: pass "
                                 "metrics={name: callable} or names, or import modelgen.thesis.sweep_metrics "
                                 "(the thesis's five)")
        metrics = list(DEFAULT_METRICS)
    if isinstance(metrics, str):
        metrics = [metrics]
    if isinstance(metrics, Mapping):
        items = []
        for name, fn in metrics.items():
            if not isinstance(name, str) or not callable(fn):
                raise ParameterError(f"`metrics` must map names to callables (got {name!r}: {fn!r})")
            items.append(fn if isinstance(fn, Reduction) and fn.names == (name,) else Reduction((name,), fn))
        names = list(metrics)
    else:
        names, items = list(metrics), []
        for name in names:
            red = (METRICS.get(name) or signal_metric(name)) if isinstance(name, str) else None
            if red is None:
                known = ", ".join(METRICS) or "none registered; import modelgen.thesis.sweep_metrics"
                raise ParameterError(f"unknown metric {name!r} (known: {known}; and for any recorded signal, "
                                     f"{', '.join(f'{k}:NAME' for k in SIGNAL_METRICS)})")
            items.append(red)
    if not names:
        raise ParameterError("`metrics` is empty: name at least one")
    if len(set(names)) != len(names):
        raise ParameterError(f"`metrics` names a metric twice: {names}")
    groups = {}
    for name, red in zip(names, items):
        groups.setdefault(id(red), (red, []))[1].append(name)
    return list(groups.values()), names


def _outputs(groups, model, method, default=False):
    """The outputs to record: what the metrics read, checked against the model (``None``: every output).
    ``default``: the metrics are the registered default (not asked for), named so in the message."""
    if any(red.outputs is None for red, _ in groups):
        return None
    always = set(model.state_names) | set(model.input_names)
    wanted = []
    for red, names in groups:
        missing = [o for o in red.outputs
                   if o not in always and o not in model.output_names and not method.output_known(model, o)]
        if missing:
            shown = missing if len(missing) <= 6 else missing[:6] + [f"... ({len(missing)} in all)"]
            hint = (f"; no `metrics` was given and these are the registered default: give this model's own, "
                    f"metrics={{name: fn(result) -> float}} or names such as 'peak:{model.state_names[0]}'"
                    if default else "")
            raise ParameterError(f"metrics {names} read {shown}, which model {model.name!r} does not have{hint}")
        wanted += [o for o in red.outputs if o not in always and o not in wanted]
    return tuple(wanted)


class _Job:
    """Everything a chunk needs, the same for every run; pickled once per sweep for a cluster."""

    def __init__(self, ref, live, method, roads, t_end, dt, controller, p0, names, positions, columns,
                 outputs, options, groups, sensitivities=None, trusted=False, x0=None, xc0=None):
        self.sensitivities = sensitivities
        self.x0, self.xc0 = x0, xc0     # checked, the same array for every run (one prepared Problem a road)
        self.trusted = trusted          # the table's parameter sets checked at once: the runs' need no check
        self.ref, self._live, self.method, self.roads = ref, live, method, roads
        self.t_end, self.dt, self.controller, self.p0 = t_end, dt, controller, p0
        self.names, self.positions, self.columns = names, positions, columns
        self.outputs, self.options, self.groups = outputs, options, groups
        self.n_sets = columns.shape[0]

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_live"}

    def backend(self):
        return self._live if getattr(self, "_live", None) is not None else self.ref.resolve()

    def params(self, i):
        p = self.p0.copy()
        p[self.positions] = self.columns[i % self.n_sets]
        return p

    def run(self, model, i, stop=None):
        """Run ``i`` with its sensitivities (the other runs are the kernel's and the scalar loop's, through
        :meth:`lane_tasks`): ``(metric values, status, message)``; a failure of any kind is reported, not raised
        (an interrupt is: ``stop``, the chunk's flag that Ctrl-C sets, stops the run with KeyboardInterrupt;
        without it, in the main thread, Ctrl-C reaches the run itself)."""
        from .sensitivities import simulate_sensitivities      # sympy: only for a sweep that asks for them

        p = self.params(i)
        try:
            result = simulate_sensitivities(METHODS[self.method], model, self.roads[i // self.n_sets], self.t_end,
                                            self.sensitivities, dt=self.dt, controller=self.controller, params=p,
                                            x0=self.x0, xc0=self.xc0, outputs=self.outputs, options=self.options,
                                            stop=stop)
        except Exception as exc:            # a run's failure is its row: blow-up, refused input
            return None, type(exc).__name__, str(exc)
        return self.row(result, p)

    def row(self, result, p):
        """The metrics of one finished run: ``(values, status, message)``, a metric's error its row."""
        try:
            values = dict(zip(self.names, p.tolist()))
            out = []
            for red, keep in self.groups:
                got = red(result, values)
                out += [got[n] for n in keep]
            return out, STATUS_OK, ""
        except Exception as exc:
            return None, type(exc).__name__, str(exc)

    def lane_tasks(self, model, idx, threads=1):
        """The chunk's runs as tasks (:func:`~modelgen.simulation.lanes.lane_groups`): kernel calls and single runs,
        each call of up to ``MAX_BLOCKS`` blocks, smaller towards the chunk's end for ``threads`` (:func:`call_sizes`).

        Returns ``(tasks, problems, rows)``: a task is a list of positions in ``idx``; ``rows`` holds the
        rows of runs refused while they were prepared.
        """
        if self.sensitivities is not None:
            return [[k] for k in range(len(idx))], {}, {}
        problems, rows = {}, {}
        prepared = _Prepared(model, self.t_end, dt=self.dt, method=self.method, outputs=self.outputs,
                             options=self.options)
        for k, i in enumerate(idx):
            try:
                problems[k] = prepared.problem(self.params(int(i)), self.controller, self.roads[int(i) // self.n_sets],
                                               self.x0, self.xc0, checked=self.trusted)
            except Exception as exc:
                rows[k] = (None, type(exc).__name__, str(exc))
        ks = sorted(problems)
        tasks = [[ks[j] for j in group] for group in lane_groups([problems[k] for k in ks], LANES * MAX_BLOCKS,
                                                                 threads)]
        return tasks, problems, rows


def _run_chunk(job, idx, threads=None) -> list:
    """The rows of the chunk's runs ``idx``: one after another in this thread, or (``threads``: the compiled
    backend's runs) on that many threads of :func:`~modelgen.simulation.threads.run_tasks`. There Ctrl-C sets
    the chunk's stop flag, which the compiled loops poll every few milliseconds and the implicit methods at
    every step, and no further run starts; before, the chunk's queued runs all ran first.

    On threads, the metrics of each task's runs are computed in this thread as the task ends, while the
    threads run the next (``run_tasks(done=...)``; a run with sensitivities is measured in its thread). The
    metrics are Python that holds the GIL, and numpy lets the GIL go in each operation on more than 500
    samples: measured in the threads, each thread's took the GIL from the other's at every such operation
    (benchmarks/README.md)."""
    model = job.backend()
    tasks, problems, rows = job.lane_tasks(model, idx, threads or 1)
    stop = np.zeros(1, dtype=np.int32) if threads else None     # None: Ctrl-C reaches a run in this thread

    def simulate(ks):
        """The results (or errors) of task ``ks``'s runs; for a run with sensitivities, its row."""
        if ks[0] not in problems:              # a run with sensitivities
            return [job.run(model, int(idx[ks[0]]), stop)]
        try:
            if len(ks) >= MIN_LANES:
                results = _run_grouped([problems[k] for k in ks], stop)
            else:
                results = [problems[ks[0]].method.run(problems[ks[0]], stop)]
        except Exception as exc:               # the task's failure (a run's, or the call's): its runs' rows
            results = [exc] * len(ks)
        for r in results:
            if isinstance(r, KeyboardInterrupt):   # a run the flag stopped: the chunk's interrupt, not a row
                raise r
        return results

    def measure(ks, results):
        if ks[0] not in problems:              # the row of a run with sensitivities, measured in its thread
            return list(zip(ks, results))
        return [(k, (None, type(r).__name__, str(r)) if isinstance(r, BaseException)
                 else job.row(r, job.params(int(idx[k])))) for k, r in zip(ks, results)]

    if threads:
        run_tasks(tasks, simulate, threads, stop, done=lambda j, results: rows.update(measure(tasks[j], results)))
    else:
        for ks in tasks:
            rows.update(measure(ks, simulate(ks)))
    return [rows[k] for k in range(len(idx))]


def _chunk_task(job, idx) -> list:
    """A chunk on a worker: its runs one after another (the worker runs as many chunks as it has threads)."""
    return _run_chunk(job, idx)


def _state(value, names):
    """An initial state as the runs take it (checked already, by :func:`prepare`): a read-only float copy in the order
    of ``names`` (a mapping by name too), or None."""
    if value is None:
        return None
    state = np.array(initial_state("state", value, names), dtype=float)
    state.setflags(write=False)
    return state


def _refused(table, columns, catalogue) -> dict:
    """``{parameter set: message}`` for the sets the parameter check refuses (every rule and bound, the whole table
    at once; ``columns``: the table's columns side by side): those runs are rows, not runs, and the others need
    no check of their own (``_Job.trusted``)."""
    if catalogue is None:
        return {}
    bad = ~accepted_rows(catalogue, table.names, columns)
    out = {}
    for j in np.flatnonzero(bad):
        try:
            ParameterSet(catalogue, {n: float(table.columns[n][j]) for n in table.names})
        except ParameterError as exc:
            out[int(j)] = str(exc)
    return out


def _catalogue(model):
    if model.catalogue is not None:
        return model.catalogue
    return MODELS[model.name]().catalogue if model.name in MODELS else None


def _pandas():
    try:
        import pandas
    except ImportError:
        raise ImportError("sweep() returns a pandas DataFrame: pip install 'modelgen[distributed]' "
                          "(or pandas alone for the embedded path)") from None
    return pandas


def _write_parquet(frame, out: Path) -> None:
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp")
    os.close(fd)
    try:
        frame.to_parquet(tmp)
        os.replace(tmp, out)                    # atomic: a reader sees the old file or the whole new one
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _out_path(out):
    if out is None:
        return None
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise ImportError("writing Parquet needs pyarrow: pip install 'modelgen[distributed]'") from None
    path = Path(out)
    if not path.parent.is_dir():
        raise ParameterError(f"`out`: the folder {str(path.parent)!r} does not exist")
    return path


def sweep(model, roads, t_end, *, dt=None, params, base=None, controller=None, metrics=None, client=None,
          chunk=None, method="rk4", backend=None, workers=None, out=None, progress=None, x0=None, xc0=None,
          **options):
    """Run ``model`` once per parameter set (and road) and measure each run: one row per run.

    Parameters
    ----------
    model, t_end, dt, method, backend, controller, **options
        As for :func:`~modelgen.simulation.simulate` (the same for every run;
        the controller is held fixed while the parameters vary).
    roads : road or list of roads
        A list: every parameter set runs on every road (a ``road`` column
        holds the road's position in the list).
    params : dict, DataFrame or design
        A grid ``{"k_f": np.linspace(1e4, 2e4, 11), "c_f": [...]}`` (full
        factorial, the last name fastest), a table of samples (DataFrame or
        :class:`~modelgen.simulation.designs.Samples`), or a seeded design
        (:class:`~modelgen.simulation.designs.Uniform`, ``Normal``,
        ``LatinHypercube``).
    base : ParameterSet or dict, optional
        The values of the parameters that do not vary (the model's defaults).
    x0, xc0 : array_like or dict, optional
        As for :func:`~modelgen.simulation.simulate`: the model's and the controller's initial
        states (arrays, or dicts by state name), the same for every run (default: at rest, zero).
    metrics : dict of name to callable, list of names, or None
        ``{name: fn(result) -> float}``, names of :data:`METRICS` or of a signal's
        :class:`SignalMetric` (``"peak:z"``, ``"rms:acceleration"``, ``"final:z"``: any
        model's state, input or output), or (None) :data:`DEFAULT_METRICS`.
    client : distributed.Client, optional
        Run the chunks as tasks on its cluster; without it the runs are
        embedded: chunk after chunk on a thread pool over all cores (the
        compiled loop releases the GIL), the metrics in the calling thread.
    chunk : int, optional
        Runs per chunk (task); by default :data:`CHUNKS_PER_THREAD` chunks
        per thread, at most :data:`MAX_CHUNK` runs each and at least
        ``LANES * workers`` (a batch-kernel call per thread).
    workers : int, optional
        Threads of the embedded path's runs (default: the CPUs); the runs' metrics are computed in the
        calling thread as the runs end (those of runs with sensitivities in their threads).
    out : path, optional
        Also write the table to this Parquet file (atomically).
    progress : bool, optional
        A progress bar of finished runs on stderr (default: when stderr is a terminal).
    sensitivities : sequence of str, optional (in ``**options``)
        Every run carries the forward sensitivities to these parameters
        (:func:`~modelgen.simulation.simulate`), for metrics that read
        ``result.sensitivities``.

    Returns
    -------
    pandas.DataFrame
        Indexed by ``run``; columns ``road`` (with a list of roads), the
        varied parameters, the metrics, ``status`` (``"ok"`` or the error's
        type) and ``message``. A run that fails is a row with NaN metrics;
        the others are kept. ``attrs`` say how it was made.

    Raises
    ------
    ParameterError, ShapeError
        For unacceptable input (an unknown parameter, an empty grid, a
        sample count below 1, an unknown metric ...), before any run.
    ImportError
        Without pandas (or pyarrow, with ``out``): the ``modelgen[distributed]`` extra.
    """
    pandas = _pandas()
    out = _out_path(out)
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"unknown `method` {method!r} (known: {', '.join(METHODS)})")
    m = METHODS[method]
    b = LinearModel(model) if isinstance(model, LinearSystem) else as_backend(model, backend, m.default_backend)
    m.check_backend(b.backend)
    sensitivities = options.pop("sensitivities", None)
    if sensitivities is not None:
        sensitivities = check_sensitivity_parameters(sensitivities, b.parameter_names, b.name)
    table = run_table(params, b.parameter_names)
    groups, metric_names = _reductions(metrics)
    outputs = _outputs(groups, b, m, default=metrics is None)
    road_list = list(roads) if isinstance(roads, (list, tuple)) else [roads]
    if not road_list:
        raise ParameterError("`roads` is an empty list")
    p0 = b.parameter_vector(base)
    for road in road_list:                          # every shared input checked before any run
        prepare(b, m, road, t_end, dt=dt, controller=controller, params=p0, x0=x0, xc0=xc0, outputs=outputs,
                options=options)
    if client is not None and not (hasattr(client, "submit") and hasattr(client, "nthreads")):
        raise ParameterError(f"`client` must be a distributed.Client (got {type(client).__name__})")
    if workers is not None:
        workers = positive_int("workers", workers)
    threads = (max(1, sum(client.nthreads().values())) if client is not None
               else (workers or os.cpu_count() or 1) if b.backend == "c" else 1)
    catalogue = _catalogue(b)
    columns = np.column_stack([table.columns[name] for name in table.names])
    refused = _refused(table, columns, catalogue)
    n_sets, n = table.n, table.n * len(road_list)
    runnable = np.array([i for i in range(n) if i % n_sets not in refused], dtype=np.int64)
    if chunk is None:
        # at least a kernel call of LANES runs per thread in every chunk (the batch kernel), at most MAX_CHUNK runs
        chunk = min(MAX_CHUNK, max(LANES * threads, math.ceil(runnable.size / (CHUNKS_PER_THREAD * threads))))
    chunk = positive_int("chunk", chunk)
    chunks = [runnable[k:k + chunk] for k in range(0, runnable.size, chunk)]
    positions = np.array([b.parameter_names.index(name) for name in table.names], dtype=np.int64)
    job = _Job(cluster.model_ref(b) if client is not None else None, b, method, road_list, t_end, dt,
               controller, p0, b.parameter_names, positions, columns, outputs, dict(options), groups,
               sensitivities, trusted=catalogue is not None, x0=_state(x0, b.state_names),
               xc0=_state(xc0, getattr(controller, "state_names", ())))

    values = np.full((n, len(metric_names)), np.nan)
    status = np.full(n, STATUS_OK, dtype=object)
    message = np.full(n, "", dtype=object)
    filled = np.zeros(n, dtype=bool)
    for i in range(n):
        if i % n_sets in refused:
            status[i], message[i], filled[i] = "ParameterError", refused[i % n_sets], True

    from tqdm import tqdm
    bar = tqdm(total=n, desc="sweep", unit="run", file=sys.stderr, leave=False,
               disable=not (sys.stderr.isatty() if progress is None else progress))
    bar.update(int(filled.sum()))

    def done(idx, result):
        fresh = ~filled[idx]                         # a chunk run twice (its worker lost) counts once
        if isinstance(result, BaseException):
            for i in idx[fresh]:
                status[i], message[i] = type(result).__name__, f"the chunk's task failed: {result}"
        else:
            for i, (vals, st, msg) in zip(idx[fresh], (r for r, f in zip(result, fresh) if f)):
                if vals is not None:
                    values[i] = vals
                status[i], message[i] = st, msg
        filled[idx] = True
        bar.update(int(fresh.sum()))

    start = time.perf_counter()
    try:
        if client is None:
            for idx in chunks:
                done(idx, _run_chunk(job, idx, threads if b.backend == "c" else None))
        else:
            cluster.run_chunks(client, _chunk_task, job, chunks, done)
    finally:
        bar.close()
    seconds = time.perf_counter() - start
    if not filled.all():
        raise ModelgenError(f"runs {np.flatnonzero(~filled)[:10].tolist()} have no result: a bug of the sweep")

    data = {}
    if len(road_list) > 1:
        data["road"] = np.arange(n) // n_sets
    for name in table.names:
        data[name] = np.tile(table.columns[name], len(road_list))
    for k, name in enumerate(metric_names):
        data[name] = values[:, k]
    data["status"], data["message"] = status, message
    frame = pandas.DataFrame(data, index=pandas.RangeIndex(n, name="run"))
    frame.attrs.update({"model": b.name, "method": method, "backend": b.backend, "parameters": list(table.names),
                        "metrics": list(metric_names), "design": table.kind, "description": table.description,
                        "grid": table.axes, "roads": [repr(r) for r in road_list], "t_end": float(t_end),
                        "dt": None if dt is None else float(dt),
                        "x0": None if job.x0 is None else job.x0.tolist(),
                        "xc0": None if job.xc0 is None else job.xc0.tolist(), "runs": n, "chunks": len(chunks),
                        "chunk": chunk, "threads": threads, "seconds": seconds,
                        "where": client.scheduler.address if client is not None else "embedded",
                        "units": {**({n: catalogue[n].unit for n in table.names} if catalogue else {}),
                                  **{n: u for red, keep in groups for n, u in red.units.items() if n in keep}}})
    if out is not None:
        _write_parquet(frame, out)
    return frame
