"""The embedded sweep of bench_sweep.py in two source trees, alternately, in fresh processes.

For a before/after of a change to the simulation path: extract the older commit with
``git archive REV | tar -x -C DIR`` and give both folders. Each round runs the sweep once per tree
(warmed up by a small sweep first, so that no compile is timed) and saves the metrics, whose
largest relative difference between the trees is printed at the end.

``--metrics peak`` (the default) is bench_sweep.py's peak force in chunks of 1,000 runs; ``--metrics
five`` the sweep's default metrics (the thesis's five) in its default chunks. ``--workers`` is the
sweep's (default: the CPUs).

Usage: ``python benchmarks/bench_sweep_trees.py OLD_TREE NEW_TREE [--runs 4000] [--rounds 2] [--metrics peak|five]
[--workers N]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

CHILD = r'''
import os, time
import numpy as np
from modelgen.parameters import APPENDIX_A
from modelgen.simulation import sweep as sw
from modelgen.simulation.designs import LatinHypercube
from modelgen.thesis.metrics import peak_force
from modelgen.thesis.roadfit import road_case
CASE = road_case("bump", t_end=1.0)
PEAK = {"peak_force": sw.Reduction(("peak_force",), peak_force, outputs=("F_a", "F_b", "F_c", "F_d"))}
base = APPENDIX_A.defaults()
box = {k: (0.8 * base[k], 1.2 * base[k]) for k in ("k_f", "c_f", "k_r", "c_r")}
sw.sweep("vehicle7dof", CASE.road, CASE.t_end, dt=0.002, params=LatinHypercube(box, n=16, seed=2), metrics=PEAK,
         progress=False)
design = LatinHypercube(box, n=int(os.environ["RUNS"]), seed=1)
five = os.environ["METRICS"] == "five"
if five:
    import modelgen.thesis.sweep_metrics  # noqa: F401  (the five, the default metrics)
    sw.sweep("vehicle7dof", CASE.road, CASE.t_end, dt=0.002, params=LatinHypercube(box, n=16, seed=2), progress=False)
workers = int(os.environ["WORKERS"]) or None
t0, c0 = time.perf_counter(), time.process_time()
f = sw.sweep("vehicle7dof", CASE.road, CASE.t_end, dt=0.002, params=design, metrics=None if five else PEAK,
             chunk=None if five else 1000, workers=workers, progress=False)
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
np.save(os.environ["OUT"], f[[c for c in f.columns if c in ("peak_force", "J1", "J2", "J3", "J4")]].to_numpy())
print(f"{len(f)} {wall} {cpu} {(f['status'] != 'ok').sum()}")
'''


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs=2, type=Path)
    ap.add_argument("--runs", type=int, default=4000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--metrics", choices=("peak", "five"), default="peak")
    ap.add_argument("--workers", type=int, default=0, help="the sweep's workers (0: its default, the CPUs)")
    args = ap.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for k, tree in enumerate(args.trees):
                env = dict(os.environ, PYTHONPATH=str(tree.resolve()), RUNS=str(args.runs),
                           OUT=str(Path(tmp) / f"peak{k}.npy"), MODELGEN_CACHE=str(Path(tmp) / f"cache{k}"),
                           METRICS=args.metrics, WORKERS=str(args.workers))
                out = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=tmp, capture_output=True,
                                     text=True, check=True).stdout.split()
                n, wall, cpu, failed = int(out[-4]), float(out[-3]), float(out[-2]), int(out[-1])
                print(f"round {r + 1} {tree}: {n} runs, {wall:.2f} s wall, {cpu:.2f} s CPU, {n / wall:.0f} runs/s, "
                      f"{failed} failed")
        a, b = (np.load(Path(tmp) / f"peak{k}.npy") for k in (0, 1))
        same_nan = np.array_equal(np.isnan(a), np.isnan(b))        # a failed run's row is NaN in both, or not
        ok = ~np.isnan(a) & ~np.isnan(b)
        diff = np.abs(a[ok] - b[ok]) / np.maximum(np.abs(a[ok]), np.finfo(float).tiny)
        print(f"largest relative difference of the metrics: {diff.max() if diff.size else 0.0:.1e}"
              f"{'' if same_nan else '; the trees failed different runs'}")
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
