"""The batch's kept threads (modelgen.simulation.threads): reused, never waiting for themselves, errors in order."""

import multiprocessing
import os
import threading
import time

import numpy as np
import pytest

from modelgen.simulation import threads
from modelgen.simulation.threads import run_tasks


def _in_thread(f, timeout=60.0):
    """f() in a daemon thread: its value, or a failure if it has not returned within ``timeout`` (a hang)."""
    box = {}
    t = threading.Thread(target=lambda: box.setdefault("value", f()), daemon=True)
    t.start()
    t.join(timeout)
    assert not t.is_alive(), "run_tasks did not return: a batch waiting for itself"
    return box["value"]


def test_the_tasks_values_come_back_in_order_and_a_second_call_reuses_the_threads():
    stop = np.zeros(1, dtype=np.int32)
    both = threading.Barrier(2, timeout=30)          # the first two tasks hold both threads at once

    def work(k):
        if k < 2:
            both.wait()
        return k * k, threading.current_thread()

    first = _in_thread(lambda: run_tasks(list(range(20)), work, 2, stop))
    assert [v for v, _ in first] == [k * k for k in range(20)]
    second = run_tasks(list(range(20)), lambda k: (k, threading.current_thread()), 2, stop)
    kept = {t for _, t in first}
    assert len(kept) == 2 and threading.current_thread() not in kept
    assert {t for _, t in second} <= kept, "the second call started new threads"


def test_a_batch_inside_a_batch_s_task_does_not_wait_for_itself():
    stop = np.zeros(1, dtype=np.int32)

    def outer(k):                 # every kept thread busy with a task that starts a batch of its own
        inner = np.zeros(1, dtype=np.int32)
        return sum(run_tasks(list(range(4)), lambda j: j + k, 2, inner))

    assert _in_thread(lambda: run_tasks([0, 1, 2], outer, 2, stop)) == [6, 10, 14]


def test_the_first_task_s_error_is_raised_and_the_others_stop():
    stop = np.zeros(1, dtype=np.int32)
    ran = []

    def work(k):
        ran.append(k)
        if k == 1:
            time.sleep(0.2)
            raise ValueError("task 1")
        if k == 3:
            raise KeyError("task 3")
        while not stop[0]:        # a compiled run: ends when the flag is set, as a stopped run
            time.sleep(0.001)
        raise KeyboardInterrupt("stopped")

    with pytest.raises(ValueError, match="task 1"):
        run_tasks([0, 1, 2, 3, 4, 5, 6, 7], work, 2, stop)
    assert stop[0] == 1
    assert 7 not in ran, "tasks started after the batch had failed"


def test_a_stopped_run_s_interrupt_does_not_hide_the_error_that_stopped_it():
    stop = np.zeros(1, dtype=np.int32)

    def work(k):
        if k == 1:
            time.sleep(0.05)
            raise RuntimeError("run 1 blew up")
        while not stop[0]:
            time.sleep(0.001)
        raise KeyboardInterrupt("stopped")   # task 0, earlier in order, stopped by task 1's failure

    with pytest.raises(RuntimeError, match="run 1 blew up"):
        run_tasks([0, 1], work, 2, stop)


def test_more_threads_than_the_kept_pool_has_get_a_larger_pool():
    stop = np.zeros(1, dtype=np.int32)
    run_tasks([0, 1], lambda k: k, 2, stop)
    four = threading.Barrier(4, timeout=30)
    assert _in_thread(lambda: run_tasks([0, 1, 2, 3], lambda k: four.wait() >= 0, 4, stop)) == [True] * 4
    assert threads._SHARED[1] >= 4


def _child(queue):
    stop = np.zeros(1, dtype=np.int32)
    queue.put(run_tasks([1, 2, 3], lambda k: k + 1, 2, stop))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
def test_a_forked_child_makes_its_own_threads():
    stop = np.zeros(1, dtype=np.int32)
    run_tasks([0, 1], lambda k: k, 2, stop)          # the parent's kept pool exists
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    child = ctx.Process(target=_child, args=(queue,))
    child.start()
    child.join(60)
    alive = child.is_alive()
    if alive:
        child.kill()
    assert not alive, "the forked child hung on its parent's threads"
    assert queue.get(timeout=5) == [2, 3, 4]
