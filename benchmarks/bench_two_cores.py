"""What two cores give a batch, against what the machine's two CPUs give two processes that share nothing.

"The batch at least 1.9x more on 2 cores than on 1" measures the code only if the machine gives a
second core. A VM's vCPUs need not: on this one the same single-threaded kernel ran 1.5x faster on one
vCPU than the other, and two processes pinned one to each vCPU gained 1.3x-2.2x over one, from minute to
minute, as the host's other work came and went. So each round here runs, one after another, each for the
same window of steady batches (``bench_batch.setup``: the 3 s bump at 1 ms, RK4, every output recorded,
each run its own k_f, k_r, c_f and c_r; a new parameter vector for every run, as a new study has):

- ``1 worker``: one process, ``simulate_batch(..., workers=1)``;
- ``2 workers``: one process, ``workers=2``;
- ``2 processes``: two processes at once, each ``workers=1``: the most two CPUs can give this work at
  that moment, with no GIL, no shared pool and no end-of-batch wait;
- ``C alone``, 1 thread and 2 threads of one process: each thread makes one kernel call of 32 runs
  (``lanes._prepared_call``, its records warm) again and again, with nothing else: no Python between the
  calls, no checks, no results, no end-of-batch wait. Its gain is what the two CPUs give the kernel's C
  itself at that moment, the ceiling of any batch in one process.

and reports, as medians of the rounds' own ratios with their interquartile range, the issue's ratio
(2 workers / 1 worker), the machine's own (2 processes / 1 worker), the batch's share of it
(2 workers / 2 processes: 1.0 when the batch loses nothing to running in one process), and the C's own
gain on two threads (C alone, 2 threads / 1 thread).

Usage: ``python benchmarks/bench_two_cores.py [--rounds 7] [--runs 128 512] [--window 3] [--vehicles 1 5]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: The child: load, warm, wait for the common start, then run batches (or, with a last argument "c", the C
#: calls alone on that many threads) until the window ends; prints runs/s.
CHILD = r"""
import json, sys, threading, time
sys.path.insert(0, sys.argv[1])
from bench_batch import DT, ROAD, T_END, problems_of, setup
from modelgen.simulation.lanes import LANES, MAX_BLOCKS, _prepared_call
from modelgen.simulation.simulate import simulate_batch
vehicle, runs, workers, start, window = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6])
m, params, controllers = setup(vehicle, runs)
if sys.argv[7:] == ["c"]:                   # each thread one call of LANES * MAX_BLOCKS runs, made again and again
    size = LANES * MAX_BLOCKS
    calls = [_prepared_call(problems_of(m, params[:size], controllers, DT), None, None)[0] for _ in range(workers)]
    if any(call() for call in calls):       # warm: records touched once
        raise SystemExit("bench_two_cores: a kernel call failed")
    done = [0] * workers
    def repeat(i):
        while time.perf_counter() - began < window:
            calls[i]()
            done[i] += size
    time.sleep(max(0.0, start - time.time()))
    began = time.perf_counter()
    threads = [threading.Thread(target=repeat, args=(i,)) for i in range(workers)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    print(json.dumps({"runs_per_s": sum(done) / (time.perf_counter() - began)}))
    raise SystemExit(0)
kw = dict(dt=DT, controllers=controllers, method="rk4", workers=workers)
simulate_batch(m, ROAD, T_END, params=params, **kw)
k = 0
def batch():
    global k
    k += 1
    return simulate_batch(m, ROAD, T_END, params=[p * (1 + 1e-9 * k) for p in params], **kw)
time.sleep(max(0.0, start - time.time()))
done, began = 0, time.perf_counter()
while time.perf_counter() - began < window:
    r = batch()
    done += len(r)
    del r
print(json.dumps({"runs_per_s": done / (time.perf_counter() - began)}))
"""


def _run(vehicle: int, runs: int, window: float, workers: list, mode: tuple = ()) -> list:
    """Start one child per entry of ``workers`` (its thread count) at one common moment; their runs/s.
    ``mode`` ``("c",)``: the C calls alone."""
    start = time.time() + 4.0                     # after every child has imported, loaded and warmed
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(HERE.parent), os.environ.get("PYTHONPATH")])))
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(HERE), str(vehicle), str(runs), str(w), repr(start),
                               repr(window), *mode], stdout=subprocess.PIPE, text=True, env=env) for w in workers]
    out = [p.communicate(timeout=120 + window)[0] for p in procs]
    if any(p.returncode for p in procs):
        raise SystemExit(f"bench_two_cores: a child failed: {[p.returncode for p in procs]}")
    return [json.loads(o.splitlines()[-1])["runs_per_s"] for o in out]


def spread(values) -> str:
    q = statistics.quantiles(values, n=4) if len(values) > 1 else [values[0]] * 3
    return f"{statistics.median(values):.2f}x ({q[0]:.2f}-{q[2]:.2f})"


def bench(vehicle: int, runs: int, rounds: int, window: float) -> None:
    one, two, pair, c_one, c_two = [], [], [], [], []
    for _ in range(rounds):
        one.append(_run(vehicle, runs, window, [1])[0])
        two.append(_run(vehicle, runs, window, [2])[0])
        pair.append(sum(_run(vehicle, runs, window, [1, 1])))
        c_one.append(_run(vehicle, runs, window, [1], ("c",))[0])
        c_two.append(_run(vehicle, runs, window, [2], ("c",))[0])
    print(f"vehicle {vehicle}, {runs} runs a batch, {rounds} rounds of {window:g} s: runs/s 1 worker "
          f"{statistics.median(one):.0f}, 2 workers {statistics.median(two):.0f}, 2 processes "
          f"{statistics.median(pair):.0f}, C alone 1 thread {statistics.median(c_one):.0f}, 2 threads "
          f"{statistics.median(c_two):.0f} | 2 workers / 1 worker {spread([b / a for a, b in zip(one, two)])} | "
          f"2 processes / 1 worker {spread([c / a for a, c in zip(one, pair)])} | 2 workers / 2 processes "
          f"{spread([b / c for b, c in zip(two, pair)])} | C alone, 2 threads / 1 thread "
          f"{spread([d / c for c, d in zip(c_one, c_two)])} | load {os.getloadavg()[0]:.2f}", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--runs", type=int, nargs="+", default=[128])
    ap.add_argument("--window", type=float, default=3.0)
    ap.add_argument("--vehicles", type=int, nargs="+", default=[1, 5])
    args = ap.parse_args(argv)
    for vehicle in args.vehicles:
        for runs in args.runs:
            bench(vehicle, runs, args.rounds, args.window)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
