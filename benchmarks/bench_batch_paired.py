"""The issue-12 batch targets as paired ratios: the scalar path and the kernel on one worker, the kernel on two.

Each round runs the three, back to back, on the same runs (``bench_batch.setup``: the 3 s slanted bump
at 1 ms, RK4, each run with its own k_f, k_r, c_f and c_r), and each ratio is the median of the
rounds' own ratios with their interquartile range: on a machine shared with other work, a slow
moment then slows both paths of a round rather than one path's median.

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


def spread(values) -> str:
    q = statistics.quantiles(values, n=4)
    return f"{statistics.median(values):.2f}x ({q[0]:.2f}-{q[2]:.2f})"


def bench(vehicle: int, runs: int, rounds: int) -> None:
    m, params, controllers = setup(vehicle, runs)
    kw = dict(dt=DT, params=params, controllers=controllers, method="rk4")
    for case in CASES.values():                # warm: loaded, the record pool filled
        simulate_batch(m, ROAD, T_END, **case, **kw)
    times = {k: [] for k in CASES}
    for _ in range(rounds):
        for k, case in CASES.items():
            start = time.perf_counter()
            results = simulate_batch(m, ROAD, T_END, **case, **kw)
            times[k].append(time.perf_counter() - start)
            del results
    per_core = [a / b for a, b in zip(times["scalar 1w"], times["lanes 1w"])]
    cores = [a / b for a, b in zip(times["lanes 1w"], times["lanes 2w"])]
    ms = {k: statistics.median(v) * 1e3 for k, v in times.items()}
    print(f"vehicle {vehicle}, {runs} runs, {rounds} rounds: scalar 1w {ms['scalar 1w']:.0f} ms, kernel 1w "
          f"{ms['lanes 1w']:.0f} ms, kernel 2w {ms['lanes 2w']:.0f} ms | per core (scalar / kernel, 1 worker) "
          f"{spread(per_core)} | kernel 1 worker / 2 workers {spread(cores)} | load {os.getloadavg()[0]:.2f}",
          flush=True)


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
