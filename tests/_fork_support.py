"""Helpers of the fork tests: a lock held by another thread while the test forks, and a forked child's answer."""

from __future__ import annotations

import multiprocessing
import threading
from contextlib import contextmanager


@contextmanager
def held_by_another_thread(lock):
    """``lock`` held by a thread of its own for the duration (as a batch or the record pool may hold it when a
    program forks)."""
    held, done = threading.Event(), threading.Event()

    def hold():
        with lock:
            held.set()
            done.wait(30)

    t = threading.Thread(target=hold)
    t.start()
    try:
        assert held.wait(30)
        yield
    finally:
        done.set()
        t.join(30)


def forked_answer(target, timeout=60.0):
    """What ``target(queue)`` puts on its queue in a forked child; an AssertionError if the child hangs."""
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=target, args=(queue,))
    child.start()
    child.join(timeout)
    alive = child.is_alive()
    if alive:
        child.kill()
    assert not alive, "the forked child hung on its parent's threads or lock"
    assert child.exitcode == 0, f"the forked child failed (exit code {child.exitcode}; its traceback is above)"
    return queue.get(timeout=5)
