"""What recording costs the batch kernel and the scalar loop: the same C calls with three recordings, side by side.

64 runs of the 3 s slanted bump at 1 ms (RK4, parameters within +-5 %), each path's C calls on one
worker thread (the batch's setting: a stop flag, no Ctrl-C watcher), wall clock, medians of 9
interleaved rounds, for three recordings: every step with all outputs (``simulate_batch``'s
default), every step with the states and inputs only (``outputs=()``), and only the first and last
step (``record_every`` = 3000). Neither path's stability check is timed.

Usage: ``python benchmarks/bench_batch_recording.py [vehicle7dof|vehicle7dof_onoff ...]``.
"""

from __future__ import annotations

import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import modelgen
from modelgen.simulation.lanes import _kernel
from modelgen.simulation.roads import SlantedBump
from modelgen.simulation.simulate import _problem

ROAD = SlantedBump(height=0.05, lr_delay=0.02)


def bench(name, rounds=9):
    m = modelgen.load(name, verbose=False)
    rng = np.random.default_rng(0)
    p0 = m.parameter_vector()
    for record_every, outputs, what in ((1, None, "every step, all outputs"), (1, (), "every step, no outputs"),
                                        (3000, (), "first and last step")):
        probs = [_problem(m, ROAD, 3.0, dt=1e-3, method="rk4", controller=None, params=p0 * rng.uniform(0.95, 1.05, p0.size),
                          x0=None, xc0=None, outputs=outputs, backend=None, options={"record_every": record_every})
                 for _ in range(64)]
        groups = [probs[j:j + 8] for j in range(0, 64, 8)]
        stop = np.zeros(1, dtype=np.int32)

        def kernel():
            with ThreadPoolExecutor(max_workers=1) as pool:
                list(pool.map(lambda g: _kernel(g, stop, None), groups))

        def scalar():
            with ThreadPoolExecutor(max_workers=1) as pool:
                list(pool.map(lambda q: m.run_loop(q, stop), probs))

        kernel(), scalar()
        times = {"kernel": [], "scalar": []}
        for _ in range(rounds):
            for key, f in (("kernel", kernel), ("scalar", scalar)):
                start = time.perf_counter()
                f()
                times[key].append(time.perf_counter() - start)
        s, k = statistics.median(times["scalar"]), statistics.median(times["kernel"])
        print(f"{name:<20} {what:<26} scalar {s * 1e3:7.1f} ms  kernel {k * 1e3:7.1f} ms  ratio {s / k:.2f}")


def main(argv=None) -> int:
    import os
    print(f"load average {os.getloadavg()[0]:.2f}")
    for name in (argv if argv else ["vehicle7dof", "vehicle7dof_onoff"]):
        bench(name)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
