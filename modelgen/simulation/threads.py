"""The threads that run a batch's compiled runs, kept from one batch to the next.

A new thread pool for every batch starts its threads again each time: 0.76 ms against 0.26 ms for
six tasks on threads kept from before (measured side by side on the 2-core AMD host), about 2 % of a
128-run batch on two cores. :func:`run_tasks` takes its threads from one pool the process keeps
(grown when a batch asks for more threads than it has, made again in a forked child). The kept pool
serves one batch at a time: a batch that starts while it is in use (from another thread of the
program, or from inside a running batch, a ``reduce`` that simulates) gets threads of its own, as
every batch did before, so that batches never queue behind one another or wait for threads that are
waiting for them.
"""

from __future__ import annotations

import os
import queue
import threading
from concurrent.futures import ThreadPoolExecutor, wait

__all__ = ["run_tasks"]

_LOCK = threading.Lock()
_SHARED = None                  # (pid, threads, executor): the pool this process keeps
_BUSY = None                    # the token of the batch running on it, if one is


def _reset_after_fork() -> None:
    """In a forked child: the parent's threads do not exist here, and its lock may have been held."""
    global _LOCK, _SHARED, _BUSY
    _LOCK, _SHARED, _BUSY = threading.Lock(), None, None


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_reset_after_fork)


def _new_pool(threads: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=threads, thread_name_prefix="modelgen-batch")


def _acquire(threads: int, token):
    """``(executor, own)``: the kept pool with at least ``threads`` threads, now the batch of ``token``'s until
    :func:`_release`; or, when it is in use, a pool of this batch's own (``own``)."""
    global _SHARED, _BUSY
    with _LOCK:
        if _SHARED is not None and _SHARED[0] != os.getpid():   # a child forked without the hook
            _SHARED, _BUSY = None, None
        if _BUSY is not None:
            return _new_pool(threads), True
        if _SHARED is None or _SHARED[1] < threads:
            if _SHARED is not None:
                _SHARED[2].shutdown(wait=False)  # idle: its threads end now
            _SHARED = (os.getpid(), threads, _new_pool(threads))
        _BUSY = token
        return _SHARED[2], False


def _release(token) -> None:
    """The kept pool free again, if the batch of ``token`` had it (also when it was interrupted before it knew)."""
    global _BUSY
    with _LOCK:
        if _BUSY is token:
            _BUSY = None


def _abandon(token) -> None:
    """The kept pool, if the batch of ``token`` has it, left to the tasks still running on it: not kept any more (its
    threads end once those tasks have), so that the next batch makes a pool of its own and does not queue behind
    them."""
    global _SHARED, _BUSY
    with _LOCK:
        if _BUSY is token:
            pool, (_SHARED, _BUSY) = _SHARED[2], (None, None)   # cleared in the statement that reads it
            pool.shutdown(wait=False)


def run_tasks(tasks, work, threads: int, stop, done=None) -> list:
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
    done : callable, optional
        ``done(k, value)``, called in this thread with each task's value as the task ends (in the order they
        end), while the other tasks run: work that holds the GIL (a sweep's metrics) kept to one thread, which
        the pool's threads, in their compiled runs most of the time, leave free, so that the threads do not
        take the GIL from each other. An exception it raises counts as task k's: the batch stops, no further
        value is handed over, and the first error in the tasks' order is raised. At most ``2 * threads``
        tasks run or wait for ``done`` at once: where ``done`` is the slower, the threads wait for it.

    Returns
    -------
    list
        ``work(task)`` of every task, in the tasks' order; with ``done``, None for each (handed over instead).

    Raises
    ------
    Exception
        The first task's (in order) that raised, other than the KeyboardInterrupt of a stopped run; only
        when every running task has ended.
    KeyboardInterrupt
        If this thread is interrupted: once the running tasks have ended, or, interrupted again while they
        end (a second Ctrl-C), at once, while they still run. Those tasks, their flag set, then end in their
        threads (a compiled run within milliseconds; Python a task runs, such as a ``reduce``, goes on to its
        end, and the process exits only after it), and the pool is not kept for the next batch. Also if
        ``stop`` was set (by the caller) before every task had run.
    """
    n = len(tasks)
    values, errors = [None] * n, {}
    if n == 0:
        return values
    order, lock, started = iter(range(n)), threading.Lock(), [0]
    threads = max(1, min(int(threads), n))
    ended = queue.SimpleQueue() if done is not None else None     # the tasks whose values are ready for done
    # with done, a task starts only while fewer than 2 x threads tasks run or wait for done (each thread a task
    # ahead of it): where done is the slower, their values (a batch's records, which a reduce would drop) would
    # otherwise pile up, up to every task's
    waiting = threading.Semaphore(2 * threads) if done is not None else None

    def runner():
        try:
            while True:
                while waiting is not None and not waiting.acquire(timeout=0.05):
                    if stop[0]:                  # the batch failed or was interrupted while this one waited
                        return
                with lock:                       # the flag read here too: no task starts once one has failed
                    k = None if stop[0] else next(order, None)
                    if k is None:
                        return
                    started[0] += 1
                try:
                    values[k] = work(tasks[k])
                except BaseException as exc:     # recorded for the caller, and the other tasks stop
                    errors[k] = exc
                    stop[0] = 1
                    return
                finally:
                    if ended is not None:
                        ended.put(k)
        finally:
            if ended is not None:
                ended.put(None)                  # this runner's last entry: its tasks' are all before it

    token, pool, own, futures, left = object(), None, False, [], False
    try:
        pool, own = _acquire(threads, token)
        try:
            for _ in range(threads):
                futures.append(pool.submit(runner))
            if ended is None:
                pending = set(futures)
                while pending:                   # waited for in slices, so that Ctrl-C reaches this thread
                    _, pending = wait(pending, timeout=0.05)
            else:
                running = len(futures)
                while running:
                    try:
                        k = ended.get(timeout=0.05)
                    except queue.Empty:          # (in slices too)
                        continue
                    if k is None:
                        running -= 1
                        continue
                    if not errors:               # none once a task (or done) has failed
                        value, values[k] = values[k], None
                        try:
                            done(k, value)
                        except Exception as exc:     # task k's error, as if its work had raised it
                            errors[k] = exc
                            stop[0] = 1
                        del value
                    waiting.release()
        except BaseException:                    # Ctrl-C: the running tasks stop
            stop[0] = 1
            raise
        finally:
            try:
                wait(futures)                    # the running tasks end (the flag stops their loops)
            except BaseException:                # interrupted again: they end without this thread waiting
                stop[0] = 1
                left = True
                raise
    finally:
        try:
            if left:
                _abandon(token)
                if own:
                    pool.shutdown(wait=False)
            elif own:
                pool.shutdown(wait=True)
        finally:                                 # interrupted yet again in there: the kept pool is not lost
            _release(token)
    if errors:
        real = [k for k in sorted(errors) if not isinstance(errors[k], KeyboardInterrupt)]
        error = errors[real[0] if real else min(errors)]
        values.clear()                           # the error's frames hold these lists: not the results too
        errors.clear()
        raise error
    if started[0] < n:
        raise KeyboardInterrupt(f"the batch was stopped before {n - started[0]} of its {n} tasks ran")
    return values
