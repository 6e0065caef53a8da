"""The threads that run a batch's compiled runs, kept from one batch to the next.

A new thread pool for every batch started its threads again each time: about half a millisecond of a
batch, 2 % of a 128-run batch on two cores (benchmarks/README.md). :func:`run_tasks` takes its threads
from one pool kept by the process instead (made again in a forked child, and larger when a batch asks
for more threads than it has). A batch started from inside a batch's run (a ``reduce`` that simulates)
gets threads of its own, so that it never waits for threads that are waiting for it.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor, wait

__all__ = ["run_tasks"]

_LOCK = threading.Lock()
_SHARED = None                  # (pid, threads, executor): the pool this process keeps
_HERE = threading.local()       # .worker is True in a pool's threads


def _mark() -> None:
    _HERE.worker = True


def _executor(threads: int):
    """``(executor, own)``: the kept pool, with at least ``threads`` threads, or (``own``) a pool for this call alone."""
    global _SHARED
    if getattr(_HERE, "worker", False):
        return ThreadPoolExecutor(max_workers=threads, initializer=_mark), True
    with _LOCK:
        pid = os.getpid()
        if _SHARED is None or _SHARED[0] != pid or _SHARED[1] < threads:
            old = _SHARED
            _SHARED = (pid, threads, ThreadPoolExecutor(max_workers=threads, thread_name_prefix="modelgen-batch",
                                                       initializer=_mark))
            if old is not None and old[0] == pid:
                old[2].shutdown(wait=False)     # its threads end once the work they were given is done
        return _SHARED[2], False


def run_tasks(tasks, work, threads: int, stop) -> list:
    """``[work(task) for task in tasks]``, computed on ``threads`` threads that take the tasks in order.

    Parameters
    ----------
    tasks : sequence
    work : callable
        Called once per task, in a pool thread.
    threads : int
        How many tasks run at once (at most ``len(tasks)`` threads are used).
    stop : ndarray of int32 (1,)
        The batch's stop flag, which the compiled loops poll: set here when a task raises or this thread
        is interrupted (Ctrl-C), so that the running tasks end early and no further task starts.

    Raises
    ------
    Exception
        The first task's (in order) that raised, other than the KeyboardInterrupt of a stopped run; only
        when every running task has ended.
    KeyboardInterrupt
        If this thread is interrupted, once the running tasks have ended.
    """
    n = len(tasks)
    values, errors = [None] * n, {}
    if n == 0:
        return values
    order, lock = iter(range(n)), threading.Lock()

    def runner():
        while not stop[0]:
            with lock:
                k = next(order, None)
            if k is None:
                return
            try:
                values[k] = work(tasks[k])
            except BaseException as exc:     # recorded for the caller, and the other tasks stop
                errors[k] = exc
                stop[0] = 1
                return

    pool, own = _executor(max(1, min(int(threads), n)))
    futures = [pool.submit(runner) for _ in range(max(1, min(int(threads), n)))]
    try:
        pending = set(futures)
        while pending:                           # waited for in slices, so that Ctrl-C reaches this thread
            _, pending = wait(pending, timeout=0.05)
    except KeyboardInterrupt:
        stop[0] = 1
        raise
    finally:
        wait(futures)                            # the running tasks end (the flag stops their loops)
        if own:
            pool.shutdown(wait=True)
    if errors:
        real = [k for k in sorted(errors) if not isinstance(errors[k], KeyboardInterrupt)]
        raise errors[real[0] if real else min(errors)]
    return values
