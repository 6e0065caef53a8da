"""Cold start (issue 12, item 4): ``import modelgen; modelgen.load(...)`` against ``import numpy, cffi``, interleaved.

Each statement runs in a fresh interpreter (``python -c``), alternating, so
that both see the same load on the machine; the figure is the ratio of the
medians, with the spread (the interquartile range). The model must be built
already (the first call builds it; that run is not timed).

Every interpreter reads compiled bytecode, as after a normal install: the children share a bytecode cache of
their own (``PYTHONPYCACHEPREFIX``, a temporary folder), written by an untimed first run of each statement.
Without it, where ``PYTHONDONTWRITEBYTECODE`` is set (as on the machines here) and the checkout is an
editable install, every start compiles modelgen's modules from source (57 ms measured), while numpy's was
compiled when pip installed it: ``--as-is`` measures that.

Usage: ``python benchmarks/bench_cold_start.py [--repeats N] [--model NAME] [--as-is]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

BASELINE = "import numpy, cffi"


def timed(code: str, env: dict) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    return time.perf_counter() - start


def quartiles(times):
    q = statistics.quantiles(times, n=4)
    return q[0], statistics.median(times), q[2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--model", default="vehicle7dof")
    ap.add_argument("--as-is", action="store_true", help="the environment as it is: no bytecode cache of our own")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="modelgen-pycache-") as prefix:
        env = dict(os.environ)
        if not args.as_is:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = prefix
        return _measure(args, env)


def _measure(args, env) -> int:
    statements = {
        "python -c pass": "pass",
        f"python -c '{BASELINE}'": BASELINE,
        "import modelgen": "import modelgen",
        f"import modelgen; modelgen.load({args.model!r})": f"import modelgen; modelgen.load({args.model!r})",
        "... and a 1 s bump at 1 ms": (f"import modelgen; m = modelgen.load({args.model!r}); "
                                       f"modelgen.simulate(m, modelgen.SlantedBump(height=0.05), 1.0, dt=0.001)"),
    }
    for code in statements.values():           # builds the model if needed, writes the bytecode; not timed
        timed(code, env)
    times = {k: [] for k in statements}
    for _ in range(args.repeats):
        for label, code in statements.items():                                # interleaved
            times[label].append(timed(code, env))
    base = statistics.median(times[f"python -c '{BASELINE}'"])
    cached = "as the environment is" if args.as_is else "bytecode cached (PYTHONPYCACHEPREFIX of its own)"
    print(f"python {sys.version.split()[0]}, {args.repeats} interleaved runs each, {cached}")
    print(f"  {'statement':<58}{'median ms':>10}{'IQR ms':>16}{'x numpy+cffi':>14}")
    for label, ts in times.items():
        lo, med, hi = quartiles(ts)
        print(f"  {label:<58}{med * 1e3:>10.0f}{f'{lo * 1e3:.0f}-{hi * 1e3:.0f}':>16}{med / base:>14.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
