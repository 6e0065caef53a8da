"""The report's figures drawn in worker processes while the stages go on computing."""

from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor

from ..errors import ParameterError
from . import figures

__all__ = ["FIGURE_WORKERS", "Drawer"]

#: Worker processes that draw the figures (the machine the report is built on has two cores; the stages
#: compute in the main process meanwhile, so drawing and computing overlap).
FIGURE_WORKERS = 2


def _start_worker():
    """Load matplotlib (headless) once in each worker, before its first figure."""
    figures._pyplot()


class Drawer:
    """Draws figures with :func:`modelgen.report.figures.draw`: at once (``workers=0``) or in worker processes.

    :meth:`draw` returns the figure's path at once; :meth:`finish` waits for
    every figure handed over and raises the first error a worker met (bad
    figure data is refused there with the message of
    :func:`~modelgen.report.figures.draw`). :meth:`close` stops the workers,
    dropping figures not yet drawn (after a failed stage).

    Parameters
    ----------
    workers : int
        Worker processes; 0 draws each figure in the calling process when it is handed over.
    """

    def __init__(self, workers: int = FIGURE_WORKERS):
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise ParameterError(f"`workers` must be a whole number >= 0 (got {workers!r})")
        self.workers = workers
        self.drawn = 0
        self._pool = None
        self._pending = []

    def draw(self, kind: str, path, **data):
        """Draw (or hand over to a worker) the figure ``kind`` of ``data`` to ``path``; returns ``path``."""
        if kind not in figures.FIGURE_KINDS:
            raise ParameterError(f"unknown figure kind {kind!r}: kinds are {', '.join(figures.FIGURE_KINDS)}")
        self.drawn += 1
        if not self.workers:
            return figures.draw(kind, path, **data)
        if self._pool is None:
            # spawn, not fork: the main process may hold the threads of a batch of simulations
            self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_start_worker)
        self._pending.append(self._pool.submit(figures.draw, kind, os.fspath(path), **data))
        return path

    def finish(self) -> float:
        """Wait for every figure handed over; returns the seconds waited. Raises a worker's first error."""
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
        """Stop the workers (figures not drawn yet are dropped)."""
        pool, self._pool = self._pool, None
        self._pending = []
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
