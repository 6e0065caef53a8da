"""The report's worker processes: they draw the figures and run the self-contained stages while the others compute."""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor

from ..errors import ParameterError
from . import figcache, figures

__all__ = ["WORKERS", "Workers"]

#: Worker processes beside the main one (the machine the report is built on has two cores: the stages
#: compute in the main process meanwhile, so drawing, the stages apart and the others overlap).
WORKERS = 2


def _draw_kept(kind: str, path: str, key, data: dict):
    """Draw the figure and keep it in the figure cache under ``key`` (see :mod:`~modelgen.report.figcache`)."""
    figures.draw(kind, path, **data)
    figcache.keep(key, path)
    return path


def _run_stage(func, context_type, figures_dir: str, gains):
    """``func`` of a fresh context in a worker: its sections and its own seconds (its figures drawn there)."""
    start = time.perf_counter()
    sections = func(context_type(figures_dir, gains))
    return sections, time.perf_counter() - start


def _context():
    """fork where the platform has it and no other thread runs (the workers start with everything this
    process has loaded and computed), else spawn."""
    methods = multiprocessing.get_all_start_methods()
    safe = "fork" in methods and threading.active_count() == 1
    return multiprocessing.get_context("fork" if safe else "spawn")


class Workers:
    """Draws figures with :func:`modelgen.report.figures.draw` and runs stages, at once or in worker processes.

    :meth:`draw` returns the figure's path at once and :meth:`stage` a
    future of a stage's ``(sections, seconds)``; :meth:`finish` waits for
    every figure handed over and raises the first error a worker met (bad
    figure data is refused there with the message of
    :func:`~modelgen.report.figures.draw`). :meth:`close` stops the workers,
    dropping what is not done yet (after a failed stage).

    Parameters
    ----------
    workers : int
        Worker processes; 0 draws each figure and runs each stage in the calling process when handed over.
    figure_cache : bool
        Reuse a figure from the figure cache (:mod:`~modelgen.report.figcache`, in the build cache's
        folder) when one was drawn of the same kind and data by the same code and settings, and keep
        each figure drawn there. ``drawn`` counts the figures drawn, ``reused`` those copied from it.

    Notes
    -----
    The workers are started with the first task (or by :meth:`start`), by
    ``fork`` where the platform has it and no other thread runs: they begin
    with what this process has loaded and computed by then (the models'
    derivations, the designed gains, the simulations the stages memoise), so
    a stage run apart does not do that again. Otherwise they are spawned.
    matplotlib is loaded by the first figure a process draws.
    """

    def __init__(self, workers: int = WORKERS, figure_cache: bool = False):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise ParameterError(f"`workers` must be a whole number >= 0 (got {workers!r})")
        if not isinstance(figure_cache, bool):
            raise ParameterError(f"`figure_cache` must be True or False (got {figure_cache!r})")
        self.workers = workers
        self.figure_cache = figure_cache
        self.drawn = 0
        self.reused = 0
        self._pool = None
        self._pending = []

    def start(self):
        """Start the worker processes now (all of them: the pool forks them on its first task)."""
        if self.workers and self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, mp_context=_context())
            self._pool.submit(int).result()
        return self

    def draw(self, kind: str, path, **data):
        """Draw (or hand over to a worker) the figure ``kind`` of ``data`` to ``path``; returns ``path``."""
        if kind not in figures.FIGURE_KINDS:
            raise ParameterError(f"unknown figure kind {kind!r}: kinds are {', '.join(figures.FIGURE_KINDS)}")
        key = figcache.figure_key(kind, data) if self.figure_cache else None
        if figcache.fetch(key, path):
            self.reused += 1
            return path
        self.drawn += 1
        if not self.workers:
            return _draw_kept(kind, path, key, data)
        self.start()
        self._pending.append(self._pool.submit(_draw_kept, kind, os.fspath(path), key, data))
        return path

    def stage(self, func, ctx) -> Future:
        """A future of ``(func(context), seconds)``, ``context`` a fresh one of ``ctx``'s folder and gains.

        ``func`` must be a module-level function that reads only the
        context's folder, parameters and gains and changes none of it.
        """
        if not self.workers:
            future = Future()
            start = time.perf_counter()
            future.set_result((func(ctx), time.perf_counter() - start))
            return future
        self.start()
        future = self._pool.submit(_run_stage, func, type(ctx), os.fspath(ctx.figures_dir), ctx.gains)
        self._pending.append(future)
        return future

    def finish(self) -> float:
        """Wait for every task handed over; returns the seconds waited. Raises a worker's first error."""
        start = time.perf_counter()
        pending, self._pending = self._pending, []
        try:
            for future in pending:
                future.result()
        except BaseException:
            for future in pending:
                future.cancel()
            raise
        return time.perf_counter() - start

    def close(self):
        """Stop the workers (what is not done yet is dropped)."""
        pool, self._pool = self._pool, None
        self._pending = []
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
