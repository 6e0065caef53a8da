"""The issue-12 batch targets as paired ratios: the scalar path and the kernel on one worker, the kernel on two.

Each round runs the cases back to back on the same runs (``bench_batch.setup``: the 3 s slanted bump
at 1 ms, RK4, each run with its own k_f, k_r, c_f and c_r), and each ratio is the median of the
rounds' own ratios with their interquartile range: on a machine shared with other work, a slow
moment then slows both paths of a round rather than one path's median. Every call gets parameter vectors
it has not seen (the runs' own, scaled by 1 + 1e-9 n): a backend reuses a vector it has checked before,
which a repeated benchmark would otherwise measure instead of a new study's preparation.

The one-worker cases also run pinned to each CPU in turn (``os.sched_setaffinity`` of the calling
thread, which the batch's worker threads inherit). A VM's two vCPUs need not be equally fast (this
machine's differed by up to 1.6x): an unpinned one-worker run lands on either, so "2 cores against 1"
is also given against the two CPUs' mean speed, ``2 / (t_2w * (1/t_cpu0 + 1/t_cpu1))``, which is 2.0
when the two workers together do what the two CPUs do alone; and the per-core ratio on each CPU.

Usage: ``python benchmarks/bench_batch_paired.py [--rounds 11] [--runs 128 256] [--vehicles 1 5]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from bench_batch import DT, ROAD, T_END, setup

from modelgen.simulation.simulate import simulate_batch

CASES = {"scalar 1w": dict(workers=1, vectorise=False), "lanes 1w": dict(workers=1), "lanes 2w": dict(workers=2)}
PINNED = {"scalar": dict(workers=1, vectorise=False), "lanes": dict(workers=1)}


def spread(values) -> str:
    q = statistics.quantiles(values, n=4)
    return f"{statistics.median(values):.2f}x ({q[0]:.2f}-{q[2]:.2f})"


def bench(vehicle: int, runs: int, rounds: int) -> None:
    m, params, controllers = setup(vehicle, runs)
    kw = dict(dt=DT, params=params, controllers=controllers, method="rk4")
    cpus = sorted(os.sched_getaffinity(0))
    pinned = cpus if len(cpus) == 2 else []
    cases = dict(CASES)
    cases.update({(k, cpu): case for cpu in pinned for k, case in PINNED.items()})
    for case in CASES.values():                # warm: loaded, the record pool filled
        simulate_batch(m, ROAD, T_END, **case, **kw)
    times = {k: [] for k in cases}
    try:
        for r in range(rounds):
            for c, (k, case) in enumerate(cases.items()):
                # vectors of their own, as a new study has: a backend keeps the vectors it checked before
                kw["params"] = [p * (1 + 1e-9 * (1 + c + r * len(cases))) for p in params]
                os.sched_setaffinity(0, {k[1]} if isinstance(k, tuple) else cpus)
                start = time.perf_counter()
                results = simulate_batch(m, ROAD, T_END, **case, **kw)
                times[k].append(time.perf_counter() - start)
                del results
    finally:
        os.sched_setaffinity(0, cpus)
    per_core = [a / b for a, b in zip(times["scalar 1w"], times["lanes 1w"])]
    cores = [a / b for a, b in zip(times["lanes 1w"], times["lanes 2w"])]
    ms = {k: statistics.median(v) * 1e3 for k, v in times.items()}
    print(f"vehicle {vehicle}, {runs} runs, {rounds} rounds: scalar 1w {ms['scalar 1w']:.0f} ms, kernel 1w "
          f"{ms['lanes 1w']:.0f} ms, kernel 2w {ms['lanes 2w']:.0f} ms | per core (scalar / kernel, 1 worker) "
          f"{spread(per_core)} | kernel 1 worker / 2 workers {spread(cores)} | load {os.getloadavg()[0]:.2f}",
          flush=True)
    if pinned:
        c0, c1 = pinned
        mean = [2 / (t2 * (1 / a + 1 / b)) for t2, a, b in zip(times["lanes 2w"], times[("lanes", c0)],
                                                                times[("lanes", c1)])]
        own = {c: [a / b for a, b in zip(times[("scalar", c)], times[("lanes", c)])] for c in pinned}
        print(f"    pinned: kernel 1w {ms[('lanes', c0)]:.0f} ms on cpu {c0}, {ms[('lanes', c1)]:.0f} ms on cpu {c1} | "
              f"2 workers against the two CPUs' mean {spread(mean)} | per core on cpu {c0} {spread(own[c0])}, "
              f"on cpu {c1} {spread(own[c1])}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=11)
    ap.add_argument("--runs", type=int, nargs="+", default=[128, 256])
    ap.add_argument("--vehicles", type=int, nargs="+", default=[1, 5])
    args = ap.parse_args(argv)
    for vehicle in args.vehicles:
        for runs in args.runs:
            bench(vehicle, runs, args.rounds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
