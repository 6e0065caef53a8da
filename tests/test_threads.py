"""The batch's kept threads (modelgen.simulation.threads): reused, never waiting for themselves, errors in order."""

import os
import threading
import time

import numpy as np
import pytest
from _fork_support import forked_answer, held_by_another_thread

from modelgen.simulation import threads
from modelgen.simulation.threads import run_tasks


@pytest.fixture(autouse=True)
def fresh_pool(monkeypatch):
    """Each test starts without a kept pool (an earlier test's may have more threads, or be in use)."""
    monkeypatch.setattr(threads, "_SHARED", None)
    monkeypatch.setattr(threads, "_BUSY", None)


def _flag():
    return np.zeros(1, dtype=np.int32)


def _in_thread(f, timeout=60.0):
    """f() in a daemon thread: its value (or its exception, raised here); a failure if it has not returned
    within ``timeout`` (a hang)."""
    box = {}

    def target():
        try:
            box["value"] = f()
        except BaseException as exc:
            box["error"] = exc

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(timeout)
    assert not t.is_alive(), "run_tasks did not return: a batch waiting for itself or for another"
    if "error" in box:
        raise box["error"]
    return box["value"]


def test_the_tasks_values_come_back_in_order_and_a_second_call_reuses_the_threads():
    both = threading.Barrier(2, timeout=30)          # the first two tasks hold both threads at once

    def work(k):
        if k < 2:
            both.wait()
        return k * k, threading.current_thread()

    first = _in_thread(lambda: run_tasks(list(range(20)), work, 2, _flag()))
    assert [v for v, _ in first] == [k * k for k in range(20)]
    second = run_tasks(list(range(20)), lambda k: (k, threading.current_thread()), 2, _flag())
    kept = {t for _, t in first}
    assert len(kept) == 2 and threading.current_thread() not in kept
    assert {t for _, t in second} <= kept, "the second call started new threads"


def test_a_batch_inside_a_batch_s_task_does_not_wait_for_itself():
    def outer(k):                 # every kept thread busy with a task that starts a batch of its own
        return sum(run_tasks(list(range(4)), lambda j: j + k, 2, _flag()))

    assert _in_thread(lambda: run_tasks([0, 1, 2], outer, 2, _flag())) == [6, 10, 14]


def test_a_batch_a_task_hands_to_another_thread_does_not_wait_for_the_busy_pool():
    def outer(k):                 # a reduce that runs a batch on a thread of its own and waits for it
        box = {}
        t = threading.Thread(target=lambda: box.setdefault("v", run_tasks([1, 2], lambda j: j * k, 2, _flag())))
        t.start()
        t.join()
        return box["v"]

    assert _in_thread(lambda: run_tasks([1, 2], outer, 2, _flag())) == [[1, 2], [2, 4]]


def test_two_batches_at_once_run_side_by_side():
    meet = threading.Barrier(2, timeout=30)          # a task of each batch must run at the same time
    a = threading.Thread(target=lambda: run_tasks([0], lambda k: meet.wait(), 1, _flag()))
    a.start()
    try:
        assert _in_thread(lambda: run_tasks([0], lambda k: meet.wait() >= 0, 1, _flag())) == [True]
    finally:
        a.join(30)


def test_a_batch_asking_for_more_threads_while_the_pool_is_in_use_gets_its_own():
    release, running = threading.Event(), threading.Event()

    def hold(k):
        running.set()
        return release.wait(30)

    a = threading.Thread(target=lambda: run_tasks([0], hold, 1, _flag()))
    a.start()
    try:
        assert running.wait(30)
        four = threading.Barrier(4, timeout=30)
        assert _in_thread(lambda: run_tasks([0, 1, 2, 3], lambda k: four.wait() >= 0, 4, _flag())) == [True] * 4
    finally:
        release.set()
        a.join(30)
    assert threads._BUSY is None
    assert run_tasks([0, 1, 2, 3], lambda k: k, 4, _flag()) == [0, 1, 2, 3]   # grown now that it is idle
    assert threads._SHARED[1] >= 4


def test_the_first_task_s_error_in_order_is_raised_and_no_task_starts_after_it():
    stop, started = _flag(), []
    three = threading.Barrier(3, timeout=30)          # tasks 0, 1 and 2 run at once

    def work(k):
        started.append(k)
        if k < 3:
            three.wait()
        if k == 0:
            time.sleep(0.2)
            raise ValueError("task 0")
        if k == 1:
            raise KeyError("task 1")          # first in time, second in order
        if k == 2:
            while not stop[0]:                # a compiled run: ends when the flag is set
                time.sleep(0.001)
            raise KeyboardInterrupt("stopped")
        return k

    with pytest.raises(ValueError, match="task 0"):
        run_tasks(list(range(10)), work, 3, stop)
    assert stop[0] == 1
    assert sorted(started) == [0, 1, 2], f"tasks started after the batch had failed: {sorted(started)}"


def test_a_stopped_run_s_interrupt_does_not_hide_the_error_that_stopped_it():
    stop = _flag()

    def work(k):
        if k == 1:
            time.sleep(0.05)
            raise RuntimeError("run 1 blew up")
        while not stop[0]:
            time.sleep(0.001)
        raise KeyboardInterrupt("stopped")   # task 0, earlier in order, stopped by task 1's failure

    with pytest.raises(RuntimeError, match="run 1 blew up"):
        run_tasks([0, 1], work, 2, stop)


def test_a_flag_set_before_the_call_stops_it_with_an_interrupt_not_missing_values():
    with pytest.raises(KeyboardInterrupt, match="3 of its 3 tasks"):
        run_tasks([1, 2, 3], lambda k: k, 2, np.ones(1, dtype=np.int32))


def test_a_failed_batch_s_error_does_not_keep_the_other_tasks_values_alive():
    import gc
    import weakref

    class Value:
        pass

    kept, made = [], threading.Event()

    def work(k):
        if k == 1:
            made.wait(30)                 # task 0's value exists before the batch fails
            raise RuntimeError("no")
        v = Value()
        kept.append(weakref.ref(v))
        made.set()
        return v

    gc.disable()
    try:
        with pytest.raises(RuntimeError) as info:
            run_tasks([0, 1], work, 2, _flag())
        assert kept and all(r() is None for r in kept), "the error's frames hold the batch's results"
        del info
    finally:
        gc.enable()


def _child(queue):
    queue.put(run_tasks([1, 2, 3], lambda k: k + 1, 2, np.zeros(1, dtype=np.int32)))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
def test_a_forked_child_makes_its_own_threads():
    run_tasks([0, 1], lambda k: k, 2, _flag())          # the parent's kept pool exists
    assert forked_answer(_child) == [2, 3, 4]


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
def test_a_child_forked_while_another_thread_holds_the_lock_has_a_lock_of_its_own():
    with held_by_another_thread(threads._LOCK):
        assert forked_answer(_child, timeout=20) == [2, 3, 4]


def test_a_batch_interrupted_while_it_takes_the_pool_leaves_it_free(monkeypatch):
    real = threads._acquire

    def interrupted(n, token):
        real(n, token)                    # the pool marked as this batch's, then Ctrl-C before the call returns
        raise KeyboardInterrupt

    monkeypatch.setattr(threads, "_acquire", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_tasks([0, 1], lambda k: k, 2, _flag())
    assert threads._BUSY is None


def test_a_second_interrupt_while_the_tasks_stop_returns_and_the_next_batch_does_not_queue_behind_them(monkeypatch):
    started, release = threading.Barrier(3, timeout=30), threading.Event()

    def slow(k):                              # a task that does not poll the flag: it ends when released
        started.wait()
        release.wait(30)
        return k

    real_wait = threads.wait

    def interrupted(futures, timeout=None):   # Ctrl-C once both tasks run, and again while they are waited for
        if timeout is not None:
            started.wait()
        raise KeyboardInterrupt

    monkeypatch.setattr(threads, "wait", interrupted)
    flag = _flag()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_tasks([0, 1], slow, 2, flag)
        assert flag[0] == 1, "the running tasks' flag was not set"
        assert threads._BUSY is None and threads._SHARED is None, "the pool its tasks still run on was kept"
        monkeypatch.setattr(threads, "wait", real_wait)
        # both old threads are still held by their tasks: a batch on the old pool would wait for them
        assert _in_thread(lambda: run_tasks([2, 3], lambda k: k * k, 2, _flag()), timeout=10) == [4, 9]
    finally:
        release.set()


def test_done_gets_every_value_once_in_the_calling_thread_while_the_other_tasks_run():
    caller, seen, gate = threading.current_thread(), [], threading.Event()

    def work(k):
        if k == 5:
            assert gate.wait(30), "task 0's value was not handed over while task 5 ran"
        return k * k, threading.current_thread()

    def done(k, value):
        assert threading.current_thread() is caller
        seen.append((k, value[0]))
        if k == 0:
            gate.set()                        # task 5 waits for this: done runs before the batch ends

    values = run_tasks(list(range(12)), work, 2, _flag(), done=done)
    assert values == [None] * 12               # each handed over, not kept twice
    assert sorted(seen) == [(k, k * k) for k in range(12)]


def test_an_error_in_done_stops_the_batch_and_is_raised_once_the_running_tasks_end():
    stop, started, running = _flag(), [], []

    def work(k):
        started.append(k)
        if k == 1:                            # still running when done fails: it must end first
            running.append(True)
            while not stop[0]:
                time.sleep(0.001)
            running.pop()
            raise KeyboardInterrupt("stopped")
        time.sleep(0.01)
        return k

    def done(k, value):
        raise ValueError(f"metric of task {k}")

    with pytest.raises(ValueError, match="metric of task 0"):
        run_tasks(list(range(50)), work, 2, stop, done=done)
    assert stop[0] == 1 and running == []
    assert len(started) < 50, "tasks went on starting after done had failed"


def test_a_task_s_error_with_done_is_raised_and_done_never_sees_that_task():
    seen = []

    def work(k):
        if k == 3:
            raise RuntimeError("run 3")
        return k

    with pytest.raises(RuntimeError, match="run 3"):
        run_tasks(list(range(6)), work, 2, _flag(), done=lambda k, v: seen.append(k))
    assert 3 not in seen


def test_done_s_error_counts_as_its_task_s_and_the_first_error_in_order_is_raised():
    handed = threading.Event()

    def work(k):
        if k == 0:                            # ends after done has failed on task 1's value
            assert handed.wait(30)
            raise RuntimeError("run 0")
        return k

    def done(k, value):
        handed.set()
        raise ValueError(f"metric of task {k}")

    with pytest.raises(RuntimeError, match="run 0"):
        run_tasks([0, 1], work, 2, _flag(), done=done)

    def fails_on_1(k, value):
        if k == 1:
            raise ValueError(f"metric of task {k}")

    stop = _flag()
    with pytest.raises(ValueError, match="metric of task 1"):     # alone, done's error is the batch's
        run_tasks(list(range(5)), lambda k: k, 1, stop, done=fails_on_1)
    assert stop[0] == 1


def test_tasks_wait_for_a_slow_done_rather_than_pile_up_their_values():
    alive, most = [0], [0]
    lock = threading.Lock()

    def work(k):
        with lock:
            alive[0] += 1                     # a value made and not yet handed over
            most[0] = max(most[0], alive[0])
        return k

    def done(k, value):
        time.sleep(0.005)                     # slower than the tasks
        with lock:
            alive[0] -= 1

    assert run_tasks(list(range(60)), work, 3, _flag(), done=done) == [None] * 60
    assert 2 <= most[0] <= 2 * 3, f"{most[0]} values waited for done at once"


def test_a_third_interrupt_as_the_pool_is_abandoned_still_frees_it(monkeypatch):
    """Ctrl-C a third time just as the pool is left to its stopping tasks (before ``_abandon`` has its lock): the
    kept pool is marked free all the same, and a later batch takes it (it was marked busy for good before)."""
    started, release = threading.Barrier(3, timeout=30), threading.Event()

    def slow(k):
        started.wait()
        release.wait(30)
        return k

    def interrupted(futures, timeout=None):
        if timeout is not None:
            started.wait()
        raise KeyboardInterrupt

    def abandon_interrupted(token):
        raise KeyboardInterrupt

    real_wait = threads.wait
    monkeypatch.setattr(threads, "wait", interrupted)
    monkeypatch.setattr(threads, "_abandon", abandon_interrupted)
    try:
        with pytest.raises(KeyboardInterrupt):
            run_tasks([0, 1], slow, 2, _flag())
        assert threads._BUSY is None, "the kept pool stayed marked as the interrupted batch's"
    finally:
        release.set()
    monkeypatch.setattr(threads, "wait", real_wait)
    pool = threads._SHARED
    assert _in_thread(lambda: run_tasks([2, 3], lambda k: k * k, 2, _flag()), timeout=10) == [4, 9]
    assert threads._SHARED is pool, "the later batch did not take the kept pool"
