"""A recorded step's outputs computed with the next step's first stage, against an earlier revision's C, in one process.

The generated C of ``--against`` (a git revision; default the commit before the fused outputs) is read
from git, compiled into the cache and loaded beside this tree's, as a second compiled model with the same
Python around it. Both run the same problems, in alternated order each round: 64 runs of the 3 s slanted
bump at 1 ms (the hydraulic vehicle: 0.6 s at 0.2 ms, from rest; RK4, parameters within +-5 %, the
hydraulic ones at their defaults), each path's C calls on one worker thread (the batch's setting:
a stop flag, no Ctrl-C watcher): the batch kernel in calls of 8 lanes and the scalar loop run by run;
for three recordings: every step with all outputs; every 10th step with all outputs (where a step that is
not recorded gains nothing and pays for the stage's test); and every step with no outputs (a control:
there the two revisions do the same work, so their ratio shows what else differs between them).

Each line is the median of ``--rounds`` rounds' own ratios (the earlier revision's time over this
one's), with their interquartile range, and the largest relative difference of a final state between
the two (both are round-off apart: the new CSE associates some sums otherwise).

The earlier revision's C must take the structures this tree's Python passes (the sizes are checked by
the C); it does for revisions of the fifth session of 2026-12-22 and the sessions just before.

Usage: ``python benchmarks/bench_fused_outputs.py [--against REV] [--rounds 15] [model ...]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from unittest import mock

import numpy as np

import modelgen
from modelgen.codegen import build
from modelgen.simulation.backends import CompiledModel
from modelgen.simulation.lanes import _kernel
from modelgen.simulation.roads import SlantedBump
from modelgen.simulation.simulate import _problem

ROAD = SlantedBump(height=0.05, lr_delay=0.02)
ROOT = Path(__file__).resolve().parents[1]
RUNS, LANES, T_END, DT = 64, 8, 3.0, 1e-3


def _git(*args) -> bytes:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True).stdout


def load_revision(name: str, rev: str) -> CompiledModel:
    """The model ``name`` compiled from the generated C of revision ``rev``."""
    folder = f"generated/{name}/"
    files = _git("ls-tree", "--name-only", rev, folder).decode().split()
    sources = {Path(f).name: _git("show", f"{rev}:{f}") for f in files}
    with mock.patch.object(build, "_current_sources", lambda *args: sources):
        return CompiledModel(build.load_extension(name, verbose=False))


def _quartiles(values):
    q = statistics.quantiles(values, n=4)
    return f"{statistics.median(values):.3f}x ({q[0]:.3f}-{q[2]:.3f})"


def bench(name: str, rev: str, rounds: int) -> None:
    models = {"earlier": load_revision(name, rev), "this": modelgen.load(name, verbose=False)}
    x0, t_end, dt = None, T_END, DT
    if "hydraulic" in name:                  # from rest, the chambers at their mean pressure; its valves' own step
        from modelgen.symbolic.hydraulics import hydraulic_vehicle
        model = hydraulic_vehicle()
        x0, t_end, dt = model.rest_state(model._checked(None)), T_END / 5, DT / 5
    rng = np.random.default_rng(0)
    p0 = models["this"].parameter_vector()
    scale = np.where([n in ("p_s", "p_0", "beta", "V_1", "V_2", "A_p", "c_v", "x_0", "p_L0")
                      for n in models["this"].parameter_names], 0.0, 1.0)
    params = [p0 * (1 + scale * rng.uniform(-0.05, 0.05, p0.size)) for _ in range(RUNS)]
    stop = np.zeros(1, dtype=np.int32)
    for outputs, every, what in ((None, 1, "every step, all outputs"), (None, 10, "every 10th step, all"),
                                 ((), 1, "every step, no outputs")):
        calls, finals = {}, {}
        for tree, m in models.items():
            probs = [_problem(m, ROAD, t_end, dt=dt, method="rk4", controller=None, params=p, x0=x0, xc0=None,
                              outputs=outputs, backend=None, options={"record_every": every}) for p in params]
            groups = [probs[j:j + LANES] for j in range(0, RUNS, LANES)]

            def kernel(groups=groups):
                with ThreadPoolExecutor(max_workers=1) as pool:
                    return [r for rs in pool.map(lambda g: _kernel(g, stop, None), groups) for r in rs]

            def scalar(m=m, probs=probs):
                with ThreadPoolExecutor(max_workers=1) as pool:
                    return list(pool.map(lambda q: m.run_loop(q, stop), probs))

            calls[tree, "kernel"], calls[tree, "scalar"] = kernel, scalar
            finals[tree] = np.array([[v[-1] for v in r.states.values()] for r in scalar()])
            assert np.array_equal(finals[tree], np.array([[v[-1] for v in r.states.values()] for r in kernel()]))
        a, b = finals["earlier"], finals["this"]
        diff = np.max(np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300))
        times = {key: [] for key in calls}
        for r in range(rounds):
            for path in ("kernel", "scalar"):
                for tree in (("earlier", "this") if r % 2 == 0 else ("this", "earlier")):
                    start = time.perf_counter()
                    calls[tree, path]()
                    times[tree, path].append(time.perf_counter() - start)
        for path in ("kernel", "scalar"):
            ratios = [a / b for a, b in zip(times["earlier", path], times["this", path])]
            print(f"{name:<22} {what:<25} {path:<6} earlier {statistics.median(times['earlier', path]) * 1e3:6.1f} ms"
                  f"  this {statistics.median(times['this', path]) * 1e3:6.1f} ms  earlier/this {_quartiles(ratios)}"
                  f"  final states apart {diff:.1e}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", default=["vehicle7dof", "vehicle7dof_onoff", "vehicle7dof_hydraulic"])
    parser.add_argument("--against", default="3a9fa2c", help="the earlier revision (default: %(default)s)")
    parser.add_argument("--rounds", type=int, default=15)
    args = parser.parse_args(argv)
    print(f"against {args.against}; load average {os.getloadavg()[0]:.2f}")
    for name in args.models:
        bench(name, args.against, args.rounds)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
