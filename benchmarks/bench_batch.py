"""The vectorised batch kernel against the scalar loop (issue 12, item 2): the same runs, side by side, ratios.

Every path integrates the same N runs (the 3 s slanted bump at 1 ms, RK4, each run with its own
k_f, k_r, c_f and c_r drawn within +-20 % of Appendix A) in this one process, the paths interleaved
in every round so that they see the same load. Per core: CPU time of the process
(``time.process_time``) on one thread. On two cores: wall-clock time of ``simulate_batch`` with 2
workers against 1 (``time.perf_counter``).

Paths:

* ``scalar C``: ``FixedStep.run`` per run (the stability check, then ``<model>_simulate``), given a stop
  flag as the batch gives it, so that the C runs in this thread.
* ``lanes C``: ``run_lanes`` per group of 8 (the same stability checks, then ``<model>_simulate_lanes``),
  on each instruction set the processor has (``avx512``, ``avx2``, ``baseline``).
* ``..., no outputs``: the same with only the states and inputs recorded (``outputs=()``).
* ``check``: the stability checks alone (Python, the same in both), so that the C loops can be
  compared without them.
* ``batch``: the whole ``simulate_batch`` call (validation, checks, loop, results), ``vectorise``
  False and True, on 1 worker; and on 2 workers against 1. Its kernel calls take up to
  ``MAX_BLOCKS`` blocks of 8 runs.
* ``..., no pool``: the same with the record pool off (``set_record_pool_limit(0)``): each run's record
  is memory from the allocator, which may have given it back to the system (a page fault per 4 KB).

Paired ratios are the median of each round's own ratio (the two paths of a round ran back to back,
under the same load); the tables' medians are per path.

Usage: ``python benchmarks/bench_batch.py [--runs 64] [--rounds 9] [--vehicles 1 5 4]``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import modelgen
from concurrent.futures import ThreadPoolExecutor

from modelgen.simulation.lanes import ISAS, _kernel, best_isa, run_lanes
from modelgen.simulation.records import record_pool_limit, set_record_pool_limit
from modelgen.simulation.roads import SlantedBump
from modelgen.simulation.simulate import _problem, simulate_batch

ROAD = SlantedBump(height=0.05, lr_delay=0.02)
T_END, DT = 3.0, 1e-3


def setup(vehicle: int, runs: int):
    """(model, parameter vectors, controllers, label) of a vehicle of the study."""
    rng = np.random.default_rng(vehicle)
    controllers = None
    if vehicle == 5:
        m = modelgen.load("vehicle7dof_onoff", verbose=False)
        base = m.parameter_vector()
    else:
        m = modelgen.load("vehicle7dof", verbose=False)
        base = m.parameter_vector()
        if vehicle == 4:
            from modelgen.thesis.vehicles import vehicle as thesis_vehicle
            v4 = thesis_vehicle(4)
            base = m.parameter_vector(v4.params)
            controllers = [v4.controller]
    params = []
    for _ in range(runs):
        p = base.copy()
        for name in ("k_f", "k_r", "c_f", "c_r"):
            p[m.parameter_names.index(name)] *= rng.uniform(0.8, 1.2)
        params.append(p)
    return m, params, controllers


def problems_of(m, params, controllers, dt, outputs=None):
    c = (controllers or [None])[0]
    return [_problem(m, ROAD, T_END, dt=dt, method="rk4", controller=c, params=p, x0=None, xc0=None,
                     outputs=outputs, backend=None, options={"record_every": 1}) for p in params]


def without_pool(f):
    """``f()`` with the record pool off (every record fresh memory, as before the pool), then restored."""
    limit = record_pool_limit()
    set_record_pool_limit(0)
    try:
        return f()
    finally:
        set_record_pool_limit(limit)


def cpu(f):
    start = time.process_time()
    f()
    return time.process_time() - start


def wall(f):
    start = time.perf_counter()
    f()
    return time.perf_counter() - start


def spread(ts):
    q = statistics.quantiles(ts, n=4) if len(ts) > 1 else [ts[0]] * 3
    return statistics.median(ts), q[0], q[2]


def bench(vehicle, runs, rounds):
    m, params, controllers = setup(vehicle, runs)
    dt = 5e-4 if vehicle == 4 else DT          # the observer's fastest pole needs the half step (as in the study)
    probs = problems_of(m, params, controllers, dt)
    bare = problems_of(m, params, controllers, dt, outputs=())          # states and inputs recorded, no outputs
    levels = [isa for isa, code in sorted(ISAS.items(), key=lambda kv: -kv[1]) if code <= ISAS[best_isa(m)]]
    groups = [probs[j:j + 8] for j in range(0, len(probs), 8)]
    bare_groups = [bare[j:j + 8] for j in range(0, len(bare), 8)]
    kw = dict(dt=dt, params=params, controllers=controllers, method="rk4")
    flag = np.zeros(1, dtype=np.int32)     # given to both paths: the C runs in this thread (no Ctrl-C watcher thread)
    paths = {
        "scalar C": lambda: [q.method.run(q, flag) for q in probs],
        "check": lambda: [q.method.check_step(q) for q in probs],
        **{f"lanes C {isa}": (lambda isa=isa: [run_lanes(g, flag, isa=isa) for g in groups]) for isa in levels},
        "scalar C, no outputs": lambda: [q.method.run(q, flag) for q in bare],
        f"lanes C {levels[0]}, no outputs": lambda: [run_lanes(g, flag) for g in bare_groups],
        "batch scalar 1w": lambda: simulate_batch(m, ROAD, T_END, workers=1, vectorise=False, **kw),
        "batch lanes 1w": lambda: simulate_batch(m, ROAD, T_END, workers=1, **kw),
    }
    def kernel_calls(workers):        # the C calls alone (checked beforehand), on 1 or 2 threads
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(lambda g: _kernel(g, None, None), groups))

    def scalar_calls(workers):
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(lambda q: m.run_loop(q, np.zeros(1, dtype=np.int32)), probs))

    walls = {
        "kernel 1 thread wall": lambda: kernel_calls(1),
        "kernel 2 threads wall": lambda: kernel_calls(2),
        "scalar loop 1 thread wall": lambda: scalar_calls(1),
        "scalar loop 2 threads wall": lambda: scalar_calls(2),
        "batch scalar 1w wall": lambda: simulate_batch(m, ROAD, T_END, workers=1, vectorise=False, **kw),
        "batch scalar 2w wall": lambda: simulate_batch(m, ROAD, T_END, workers=2, vectorise=False, **kw),
        "batch lanes 1w wall": lambda: simulate_batch(m, ROAD, T_END, workers=1, **kw),
        "batch lanes 2w wall": lambda: simulate_batch(m, ROAD, T_END, workers=2, **kw),
    }
    # the record pool off: measured in rounds of their own (turning the pool off empties it, and the paths
    # after it would pay for that)
    pooled = {
        "batch scalar 1w wall, no pool": lambda: without_pool(
            lambda: simulate_batch(m, ROAD, T_END, workers=1, vectorise=False, **kw)),
        "batch lanes 1w wall, no pool": lambda: without_pool(lambda: simulate_batch(m, ROAD, T_END, workers=1, **kw)),
        "batch scalar 1w wall, pool": walls["batch scalar 1w wall"],
        "batch lanes 1w wall, pool": walls["batch lanes 1w wall"],
    }
    for f in list(paths.values()) + list(walls.values()):
        f()                                   # warm: loaded, cached vectors, the record pool filled
    times = {k: [] for k in list(paths) + list(walls)}
    for _ in range(rounds):
        for k, f in paths.items():
            times[k].append(cpu(f))
        for k, f in walls.items():
            times[k].append(wall(f))
    times.update({k: [] for k in pooled})
    for _ in range(rounds):
        for k, f in pooled.items():
            if k.endswith(", pool"):
                f()                            # the pool filled again after the runs without it (untimed)
            times[k].append(wall(f))
    # agreement of the two paths on this work
    a = simulate_batch(m, ROAD, T_END, workers=1, vectorise=False, **kw)
    b = simulate_batch(m, ROAD, T_END, workers=1, **kw)
    worst = max(np.max(np.abs(x.states[n] - y.states[n])) / max(np.max(np.abs(x.states[n])), 1e-300)
                for x, y in zip(a, b) for n in x.states)
    med = {k: spread(v) for k, v in times.items()}
    paired = lambda a, b: spread([x / y for x, y in zip(times[a], times[b])])   # round by round: the same load
    n_eval = runs * round(T_END / dt) * 4
    print(f"\nvehicle {vehicle} ({m.name}), {runs} runs of {round(T_END / dt)} RK4 steps, {rounds} rounds; "
          f"worst difference lanes vs scalar: {worst:.1e} of a state's peak; best isa {levels[0]}")
    print(f"{'path':<24}{'median s':>10}{'IQR':>20}{'runs/s':>10}")
    for k, (md, lo, hi) in med.items():
        print(f"{k:<24}{md:>10.4f}{f'{lo:.4f}-{hi:.4f}':>20}{runs / md:>10.0f}")
    chk = med["check"][0]
    best = f"lanes C {levels[0]}"
    print("ratios (per core, CPU time):")
    print(f"  scalar C / lanes C {levels[0]}:             {med['scalar C'][0] / med[best][0]:.2f}")
    print(f"  the C loops alone (minus the checks):   {(med['scalar C'][0] - chk) / (med[best][0] - chk):.2f}")
    nb = f"lanes C {levels[0]}, no outputs"
    print(f"  no outputs recorded, with the checks:   {med['scalar C, no outputs'][0] / med[nb][0]:.2f}")
    print(f"  no outputs recorded, minus the checks:  "
          f"{(med['scalar C, no outputs'][0] - chk) / (med[nb][0] - chk):.2f}")
    for isa in levels[1:]:
        print(f"  lanes C {isa} / lanes C {levels[0]}:        {med[f'lanes C {isa}'][0] / med[best][0]:.2f}")
    print(f"  simulate_batch vectorise False / True:  {med['batch scalar 1w'][0] / med['batch lanes 1w'][0]:.2f}")
    print("ratios (wall clock, 1 worker / 2 workers):")
    print(f"  simulate_batch scalar: {med['batch scalar 1w wall'][0] / med['batch scalar 2w wall'][0]:.2f}   "
          f"simulate_batch lanes: {med['batch lanes 1w wall'][0] / med['batch lanes 2w wall'][0]:.2f}")
    print(f"  the C calls alone: scalar loop {med['scalar loop 1 thread wall'][0] / med['scalar loop 2 threads wall'][0]:.2f}"
          f"   kernel {med['kernel 1 thread wall'][0] / med['kernel 2 threads wall'][0]:.2f}")
    print("paired ratios (median and IQR of the rounds' own ratios):")
    for label, a, b_ in (("simulate_batch per core, wall, 1 worker: scalar / lanes", "batch scalar 1w wall",
                          "batch lanes 1w wall"),
                         ("simulate_batch per core, CPU: scalar / lanes", "batch scalar 1w", "batch lanes 1w"),
                         ("simulate_batch lanes, 1 worker / 2 workers", "batch lanes 1w wall", "batch lanes 2w wall"),
                         ("the kernel's C calls, 1 thread / 2 threads", "kernel 1 thread wall", "kernel 2 threads wall"),
                         ("without the record pool, per core: scalar / lanes", "batch scalar 1w wall, no pool",
                          "batch lanes 1w wall, no pool"),
                         ("the record pool's gain, lanes: without / with", "batch lanes 1w wall, no pool",
                          "batch lanes 1w wall, pool"),
                         ("the record pool's gain, scalar: without / with", "batch scalar 1w wall, no pool",
                          "batch scalar 1w wall, pool")):
        md, lo, hi = paired(a, b_)
        print(f"  {label:<58}{md:6.2f}  ({lo:.2f}-{hi:.2f})")
    print(f"  kernel on 2 threads against the scalar loop on 1, runs/s: "
          f"{med['scalar loop 1 thread wall'][0] / med['kernel 2 threads wall'][0]:.2f}")
    print(f"ns per evaluation (C loops minus checks): scalar {(med['scalar C'][0] - chk) / n_eval * 1e9:.0f}, "
          f"lanes {(med[best][0] - chk) / n_eval * 1e9:.0f} per lane")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--vehicles", type=int, nargs="+", default=[1, 5, 4])
    args = ap.parse_args(argv)
    import os
    print(f"load average {os.getloadavg()[0]:.2f}")
    for v in args.vehicles:
        bench(v, args.runs, args.rounds)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
