"""Benchmark of parameter sweeps (issue 13): runs per second embedded and on a 2-worker LocalCluster, and the cost of a chunk.

Vehicle 1 (the passive car) on the compiled ``vehicle7dof`` model, RK4 at
2 ms over a 1 s slanted bump (500 steps: the rear tyres have left the
bump), its front and rear springs and dampers drawn by a Latin hypercube
(+-20 % of Appendix A). Measured, in one run:

(a) the 100,000-run sweep with one cheap metric, the peak suspension force
    (four force outputs recorded): embedded (threads on both cores) and on
    a LocalCluster of 2 worker processes of 1 thread each;
(b) a 10,000-run sweep with the thesis's five (peak force and J1-J4, the
    default metrics), the same two ways: what the metrics cost;
(c) the scheduler's overhead per chunk: chunks of no runs sent through the
    sweep's own task, time per chunk, beside a bare Dask task (``client.map``
    of a function that returns its argument) on the same cluster.

Sweeps (a) and (b) run in chunks of 1,000 runs. The cluster is started,
and every worker has loaded the model and run a warm-up sweep, before any
clock starts; the start-up is reported on its own. Usage: ``python
benchmarks/bench_sweep.py [--runs N] [--five-runs N] [--empty-chunks N]``.
Timings are not asserted anywhere.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import numpy as np

import modelgen.thesis.sweep_metrics  # noqa: F401  (the five, by name)
from modelgen.parameters import APPENDIX_A
from modelgen.simulation import cluster as cl
from modelgen.simulation import sweep as sw
from modelgen.simulation.designs import LatinHypercube
from modelgen.thesis.metrics import peak_force
from modelgen.thesis.roadfit import road_case

CASE = road_case("bump", t_end=1.0)
DT = 0.002
VARIED = ("k_f", "c_f", "k_r", "c_r")
PEAK = {"peak_force": sw.Reduction(("peak_force",), peak_force, outputs=("F_a", "F_b", "F_c", "F_d"))}


def design(n, seed=1):
    base = APPENDIX_A.defaults()
    return LatinHypercube({k: (0.8 * base[k], 1.2 * base[k]) for k in VARIED}, n=n, seed=seed)


def run(n, metrics, client=None, chunk=1000):
    start = time.perf_counter()
    frame = sw.sweep("vehicle7dof", CASE.road, CASE.t_end, dt=DT, params=design(n), metrics=metrics,
                     client=client, chunk=chunk, progress=False)
    seconds = time.perf_counter() - start
    failed = int((frame["status"] != "ok").sum())
    return frame, seconds, failed


def empty_chunks(client, count):
    """Seconds per chunk of no runs through the sweep's own task (the job held on the cluster, as a sweep does)."""
    captured = {}
    real = cl.run_chunks

    def capture(client_, task, job, chunks, on_done):
        captured["job"] = job
        real(client_, task, job, chunks, on_done)

    cl.run_chunks = capture
    try:
        run(4, PEAK, client, chunk=4)
    finally:
        cl.run_chunks = real
    empty = [np.empty(0, dtype=np.int64)] * count
    times = []
    for _ in range(3):                                   # the median of three rounds
        finished = []
        start = time.perf_counter()
        cl.run_chunks(client, sw._chunk_task, captured["job"], empty, lambda idx, out: finished.append(out))
        times.append(time.perf_counter() - start)
        assert len(finished) == count and all(out == [] for out in finished)
    return statistics.median(times) / count


def _nothing(x):
    return x


def bare_tasks(client, count):
    """Seconds per task of Dask alone: ``client.map`` of a function that returns its argument, gathered."""
    times = []
    for _ in range(3):
        start = time.perf_counter()
        client.gather(client.map(_nothing, range(count), pure=False))
        times.append(time.perf_counter() - start)
    return statistics.median(times) / count


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100_000)
    parser.add_argument("--five-runs", type=int, default=10_000)
    parser.add_argument("--empty-chunks", type=int, default=2_000)
    args = parser.parse_args(argv)
    print(f"Python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} CPUs; vehicle 1 on "
          f"vehicle7dof, RK4 dt = {DT * 1e3:g} ms, t_end = {CASE.t_end:g} s ({round(CASE.t_end / DT)} steps)")
    sw.sweep("vehicle7dof", CASE.road, CASE.t_end, dt=DT, params=design(8), metrics=PEAK, progress=False)

    rows = []
    frame, s, failed = run(args.runs, PEAK)
    rows.append(("(a) peak force, embedded (2 threads)", args.runs, s, failed, frame.attrs["chunks"]))
    embedded_peak = frame["peak_force"].to_numpy()
    frame5, s5, failed5 = run(args.five_runs, None)
    rows.append(("(b) the five, embedded (2 threads)", args.five_runs, s5, failed5, frame5.attrs["chunks"]))

    start = time.perf_counter()
    cluster, client = cl.local_cluster(2)
    client.wait_for_workers(2)
    up = time.perf_counter() - start
    start = time.perf_counter()
    run(64, None, client, chunk=8)                              # every worker builds and imports, off the clock
    warm = time.perf_counter() - start
    try:
        frame, s, failed = run(args.runs, PEAK, client)
        rows.append(("(a) peak force, LocalCluster 2 x 1", args.runs, s, failed, frame.attrs["chunks"]))
        same = np.array_equal(frame["peak_force"].to_numpy(), embedded_peak, equal_nan=True)
        frame, s, failed = run(args.five_runs, None, client)
        rows.append(("(b) the five, LocalCluster 2 x 1", args.five_runs, s, failed, frame.attrs["chunks"]))
        per_chunk = empty_chunks(client, args.empty_chunks)
        per_task = bare_tasks(client, args.empty_chunks)
    finally:
        client.close()
        cluster.close()

    print(f"\nLocalCluster of 2 processes up in {up:.1f} s; first sweep (each worker imports modelgen, writes the "
          f"sources its task carries and loads or builds the model) {warm:.1f} s")
    print(f"\n| sweep | runs | chunks | s | runs/s | failed |\n|---|---:|---:|---:|---:|---:|")
    for label, n, s, failed, chunks in rows:
        print(f"| {label} | {n:,} | {chunks} | {s:.1f} | {n / s:,.0f} | {failed} |")
    print(f"\n(a) cluster table identical to the embedded one: {same}")
    print(f"(c) scheduler overhead: {per_chunk * 1e3:.2f} ms per empty chunk, {per_task * 1e3:.2f} ms per bare "
          f"Dask task (client.map of a no-op); {args.empty_chunks} each, median of 3 rounds")
    print(f"load average at the end: {', '.join(f'{v:.1f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
