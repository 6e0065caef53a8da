"""A C call that Ctrl-C can stop: run in a worker thread while the main thread waits in slices."""

from __future__ import annotations

__all__ = ["interruptible"]


def interruptible(call, flag):
    """``call()`` in a worker thread, waited for in slices: Ctrl-C sets ``flag`` (polled by the C loop), waits, re-raises.

    The worker is always waited for before anything propagates, also when the interrupt arrives
    while it is being started or while this thread waits for it to stop: the C loop writes into
    arrays that its caller frees as the exception unwinds (returning early crashed the interpreter).
    """
    import threading

    out = {}

    def target():
        out["code"] = call()

    worker = threading.Thread(target=target, name="modelgen-simulate", daemon=True)
    try:
        worker.start()
        while worker.is_alive():
            worker.join(0.05)
    except BaseException:
        flag[0] = 1
        while True:
            try:
                worker.join()
                break
            except KeyboardInterrupt:       # a second Ctrl-C: the loop stops within milliseconds anyway
                continue
            except RuntimeError:            # interrupted before the thread started: nothing runs
                break
        raise
    return out["code"]
