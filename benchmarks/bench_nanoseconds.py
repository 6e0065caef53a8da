"""Where each nanosecond of an evaluation goes (issue 12): the scalar loop of vehicles 1 and 4, part by part.

Every part is a difference of two measurements of the same work, each the median of ``--rounds``
interleaved rounds of CPU time in this one process (a C harness's own clock for the model alone):

- the model's right-hand side alone: a C harness (compiled with modelgen's flags, linked with the
  generated ``<model>_model.c`` as the library is, so nothing inlines across) calls ``<model>_rhs``
  500,000 times on a state that moves a little every call, less the same harness around an rhs that only
  zeroes its output (the call and the state's update);
- its transcendental calls: the same harness with every ``mg_sincos`` replaced by a two-flop stand-in;
  the difference is what the sines and cosines cost;
- the loop around it (road, stage, RK4 combinations, blow-up checks): vehicle 1's ``run_loop``, final
  state kept, minus four right-hand sides a step;
- the controller products: vehicle 4's loop (LQR and Kalman observer) minus vehicle 1's;
- recording: every step's state, control and outputs (``outputs`` all, ``record_every`` 1) minus the
  final state alone;
- Python: the whole ``simulate()`` call (validation, the step's stability check, results) minus its loop.

The flop counts are the code generator's (``meta["rhs_flops"]``, and ``meta["rhs_outputs_flops"]`` of the
function a recorded step calls for its first stage and its outputs; counted from the CSE'd C).

Usage: ``python benchmarks/bench_nanoseconds.py [--rounds 15]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from modelgen.codegen.build import CFLAGS, GENERATED, find_compiler
from modelgen.simulation import METHODS, load, simulate
from modelgen.simulation.problem import prepare
from modelgen.simulation.roads import SlantedBump
from modelgen.thesis.vehicles import vehicle

ROAD = SlantedBump(height=0.05, lr_delay=0.02)
T_END, DT = 3.0, 1e-3
CALLS = 500_000

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{name}.h"
#define NX {nx}
int main(void)
{{
    double x[NX] = {{ {x} }}, u[{nu}] = {{ 0 }}, w[{nw}] = {{ 0 }}, p[{np}] = {{ {p} }}, dx[NX];
    double best = 1e30, sink = 0.0;
    int rep, i, j;
    for (rep = 0; rep < 7; rep++) {{
        struct timespec a, b;
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &a);
        for (i = 0; i < {calls}; i++) {{
            {name}_rhs(0.0, x, u, w, p, dx);
            for (j = 0; j < NX; j++) x[j] += 1e-12 * dx[j];    /* the next call sees another state */
            sink += dx[0];
        }}
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &b);
        double ns = ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / {calls};
        if (ns < best) best = ns;
    }}
    printf("%.3f %g\n", best, sink);
    return 0;
}}
"""

STAND_IN = ("static inline void trivial_sincos(double x, double *s, double *c) { *s = x; *c = 1.0 - x; }\n")


def harness_ns(name, model, x, p, trig=True, empty=False) -> float:
    """ns per ``<name>_rhs`` call in the C harness; ``trig=False``: every mg_sincos a two-flop stand-in;
    ``empty``: an rhs that only zeroes dx (the harness's own call and state update)."""
    source = (GENERATED / name / f"{name}_model.c").read_text()
    if empty:
        source = (f'#include <string.h>\n#include "{name}.h"\n'
                  f"void {name}_rhs(double t, const double *x, const double *u, const double *w, const double *p, "
                  f"double *dx) {{ (void)t; (void)x; (void)u; (void)w; (void)p; memset(dx, 0, {model.n_x} * "
                  f"sizeof(double)); }}\n")
    elif not trig:
        head, rhs = source.split(f"void {name}_rhs(", 1)
        source = head + STAND_IN + f"void {name}_rhs(" + rhs.replace("mg_sincos(", "trivial_sincos(")
    cc = find_compiler()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "model.c").write_text(source)
        (tmp / "main.c").write_text(HARNESS.format(
            name=name, nx=model.n_x, nu=max(model.n_u, 1), nw=max(len(model.meta["road_inputs"]), 1),
            np=model.n_p, x=", ".join(repr(float(v)) for v in x), p=", ".join(repr(float(v)) for v in p),
            calls=CALLS))
        exe = tmp / "harness"
        built = subprocess.run(cc + list(CFLAGS) + [f"-I{GENERATED / name}", str(tmp / "main.c"), str(tmp / "model.c"),
                                                    "-o", str(exe), "-lm"], capture_output=True, text=True)
        if built.returncode != 0:
            raise SystemExit(f"the harness did not compile:\n{built.stderr}")
        out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return float(out.split()[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=15)
    args = ap.parse_args(argv)
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.1f}")
    cm = load("vehicle7dof", verbose=False)
    v1, v4 = vehicle(1), vehicle(4)
    n_steps = int(round(T_END / DT))
    evals = 4 * n_steps

    def problem(v, outputs=(), every=n_steps):
        return prepare(cm, METHODS["rk4"], ROAD, T_END, dt=DT, controller=v.controller, params=v.params,
                       outputs=outputs, options={"record_every": every})

    cases = {"v1": problem(v1), "v4": problem(v4), "v1 recorded": problem(v1, tuple(cm.output_names), 1)}
    flag = np.zeros(1, dtype=np.int32)
    times = {k: [] for k in (*cases, "v1 simulate")}
    for _ in range(args.rounds):
        for key, q in cases.items():
            start = time.process_time()
            cm.run_loop(q, stop=flag)
            times[key].append(time.process_time() - start)
        start = time.process_time()
        simulate(cm, ROAD, T_END, dt=DT, controller=v1.controller, params=v1.params, outputs=(),
                 record_every=n_steps)
        times["v1 simulate"].append(time.process_time() - start)
    ns = {k: statistics.median(v) / evals * 1e9 for k, v in times.items()}
    iqr = {k: [q / evals * 1e9 for q in statistics.quantiles(v, n=4)[::2]] for k, v in times.items()}

    p = cm.parameter_vector(v1.params)
    x = np.zeros(cm.n_x)
    x[2], x[3] = 0.01, -0.02                     # small pitch and roll, as on the bump
    full = [harness_ns(cm.name, cm, x, p) for _ in range(3)]
    stand_in = [harness_ns(cm.name, cm, x, p, trig=False) for _ in range(3)]
    empty = min(harness_ns(cm.name, cm, x, p, empty=True) for _ in range(3))
    rhs, arith = min(full) - empty, min(stand_in) - empty
    flops = cm.meta["rhs_flops"]
    print(f"\nvehicle 1, RK4, {T_END:g} s bump at {DT * 1e3:g} ms: {evals} evaluations a run; the generator counts "
          f"{flops['flops']} flops ({flops['add']} add, {flops['mul']} mul, {flops['div']} div) and calls "
          f"{flops['calls']} per rhs; at a recorded step, the rhs and every output in one function (computed with "
          f"the next step's first stage) {cm.meta['rhs_outputs_flops']['flops']} flops and calls "
          f"{cm.meta['rhs_outputs_flops']['calls']}\n")
    rows = [
        ("model arithmetic", arith, f"harness, sincos replaced, minus an empty rhs's {empty:.1f} ns (min of 3 x 7; "
                                    f"full rhs {rhs:.1f} ns)"),
        ("transcendental calls (sincos of each angle)", rhs - arith, "harness, full minus replaced"),
        ("loop: road, stage, RK4 combinations, checks", ns["v1"] - rhs,
         f"run_loop {ns['v1']:.1f} ns (IQR {iqr['v1'][0]:.1f}-{iqr['v1'][1]:.1f}) minus the harness's rhs"),
        ("controller products (vehicle 4)", ns["v4"] - ns["v1"],
         f"vehicle 4 {ns['v4']:.1f} ns (IQR {iqr['v4'][0]:.1f}-{iqr['v4'][1]:.1f}) minus vehicle 1"),
        ("recording every step's state, control and outputs", ns["v1 recorded"] - ns["v1"],
         f"{ns['v1 recorded']:.1f} ns minus {ns['v1']:.1f} ns"),
        ("Python: validation, stability check, results", ns["v1 simulate"] - ns["v1"],
         f"simulate() {ns['v1 simulate']:.1f} ns minus run_loop {ns['v1']:.1f} ns"),
    ]
    print(f"| part | ns per evaluation | how measured |\n|---|---:|---|")
    for part, value, how in rows:
        print(f"| {part} | {value:.1f} | {how} |")
    print(f"\nthe model's arithmetic at {flops['flops'] / arith:.2f} flop/ns; the whole rhs at "
          f"{flops['flops'] / rhs:.2f} counted flop/ns")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
