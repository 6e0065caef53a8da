"""Where a batch's wall clock goes, thread by thread: its C calls, and the time outside them.

Each of the compiled model's two batch functions (``<model>_simulate_blocks``, the kernel, and
``<model>_loop_eigenvalues_blocks``, the step check) is wrapped to note when each call starts and
ends, in which thread. For each batch (``bench_batch.setup``: the 3 s bump at 1 ms, RK4, every output
recorded, each run its own k_f, k_r, c_f and c_r, new vectors every call) it prints the whole call, when
the first C call started (the work before any run: the inputs checked, the problems made, the threads
started), each thread's time in C, and when each thread's last C call ended. The time in C divided by the
number of threads against the whole call is what the time outside C costs: the work before the first
call, the Python between the calls, the waits for the GIL and, at the end, for the other thread. Runs the
scalar loop takes (a group's last one or two) are not wrapped and count as outside C; at 128 runs there
are none. "C per thread" is the mean over the threads that made a C call.

Usage: ``python benchmarks/bench_timeline.py [--runs 128] [--batches 16] [--workers 1 2] [--vehicles 1 5]``.
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time

from bench_batch import DT, ROAD, T_END, setup

from modelgen.simulation.simulate import simulate_batch

WRAPPED = ("simulate_blocks", "loop_eigenvalues_blocks")


def bench(vehicle: int, runs: int, batches: int, workers: int) -> None:
    m, params, controllers = setup(vehicle, runs)
    log, f = [], m._f
    originals = {name: f[name] for name in WRAPPED}

    def timed(fn):
        def call(*args):
            start = time.perf_counter()
            try:
                return fn(*args)
            finally:
                log.append((threading.get_ident(), start, time.perf_counter()))
        return call

    kw = dict(dt=DT, controllers=controllers, method="rk4", workers=workers)
    rows = []
    try:
        for name in WRAPPED:
            f[name] = timed(originals[name])
        simulate_batch(m, ROAD, T_END, params=params, **kw)                 # warm: loaded, records pooled
        for k in range(batches):
            log.clear()
            start = time.perf_counter()
            results = simulate_batch(m, ROAD, T_END, params=[p * (1 + 1e-9 * (k + 1)) for p in params], **kw)
            whole = time.perf_counter() - start
            del results
            threads = sorted({e[0] for e in log})
            busy = [sum(e[2] - e[1] for e in log if e[0] == t) for t in threads]
            ends = [max(e[2] for e in log if e[0] == t) - start for t in threads]
            rows.append((whole, min(e[1] for e in log) - start, busy, ends))
    finally:
        f.update(originals)
    ms = lambda v: f"{1e3 * statistics.median(v):.2f}"
    print(f"vehicle {vehicle}, {runs} runs, {workers} worker(s), {batches} batches: whole {ms([r[0] for r in rows])} ms, "
          f"first C call at {ms([r[1] for r in rows])} ms, C per thread {ms([statistics.mean(r[2]) for r in rows])} ms, "
          f"outside C per thread {ms([r[0] - statistics.mean(r[2]) for r in rows])} ms, the threads' last C calls "
          f"ending {ms([max(r[3]) - min(r[3]) for r in rows])} ms apart", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=128)
    ap.add_argument("--batches", type=int, default=16)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--vehicles", type=int, nargs="+", default=[1, 5])
    args = ap.parse_args(argv)
    for vehicle in args.vehicles:
        for workers in args.workers:
            bench(vehicle, args.runs, args.batches, workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
