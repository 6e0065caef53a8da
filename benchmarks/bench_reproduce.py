"""The main job on a warm cache (issue 12, item 5): ``python -m modelgen reproduce``, its wall time and stage times.

Each run is a fresh ``python -m modelgen reproduce --format json`` into a new
folder under the system's temporary folder (removed afterwards); the wall
time is measured around the process, the stage times are the report's own
(its JSON). One run first warms the build cache and is not timed. With
``--baseline SRC`` (a source tree of another commit, e.g. extracted with
``git archive <commit> | tar -x -C SRC``) that tree's command runs too,
alternating with this one so that both see the same load on the machine;
the table then has both columns and their ratio. The CPU time is that of the
process and its worker processes (user + system). The machine's load average
is printed before, during and after: other processes on a shared machine slow
every figure (and take the second core the workers need), so read the
medians and their spread (interquartile range).

With ``--no-figure-cache`` every figure is drawn (the figure cache, which
copies the figures whose data did not change, is not used), by both trees:
a baseline without that option (before the figure cache) draws every figure anyway.

Usage: ``python benchmarks/bench_reproduce.py [--repeats N] [--baseline SRC] [--no-figure-cache]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_once(source: Path, scratch: Path, k: int, extra=()) -> dict:
    """One reproduce with ``source`` first on the path: ``{"wall": s, "stages": {name: s}, "seconds": s}``."""
    out = scratch / f"report-{source.name}-{k}"
    env = dict(os.environ, PYTHONPATH=str(source))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "modelgen", "reproduce", "--out", str(out), "--format", "json",
                           "--no-progress", *extra], capture_output=True, text=True, env=env, cwd=scratch)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)      # the process and the workers it reaped
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        raise SystemExit(f"reproduce from {source} failed:\n{proc.stderr[-3000:]}")
    data = json.loads(proc.stdout)
    shutil.rmtree(out, ignore_errors=True)
    stages = {s["name"]: s["seconds"] for s in data["stages"]}
    if "figures" in data:
        stages["(figures drawn)"] = data["figures"]["drawn"]
    wait = data.get("workers", {}).get("wait_seconds")
    if wait is not None:
        stages["(wait for the workers)"] = wait
    return {"wall": wall, "cpu": cpu, "stages": stages}


def _has_option(source: Path, option: str) -> bool:
    """Whether ``reproduce`` of the tree ``source`` takes ``option`` (a baseline may be older than it)."""
    env = dict(os.environ, PYTHONPATH=str(source))
    proc = subprocess.run([sys.executable, "-m", "modelgen", "reproduce", "--help"], capture_output=True, text=True,
                          env=env)
    return option in proc.stdout


def quartiles(times):
    if len(times) < 2:
        return times[0], times[0], times[0]
    q = statistics.quantiles(times, n=4)
    return q[0], statistics.median(times), q[2]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", type=Path, default=None, help="a source tree to run alternately, for the ratio")
    ap.add_argument("--no-figure-cache", action="store_true",
                    help="draw every figure (reproduce --no-figure-cache), in both trees, instead of reusing "
                         "the unchanged ones from the figure cache")
    args = ap.parse_args(argv)
    sources = {"this tree": ROOT}
    if args.baseline is not None:
        sources = {"baseline": args.baseline.resolve(), "this tree": ROOT}
    scratch = Path(tempfile.mkdtemp(prefix="bench-reproduce-"))
    try:
        load_before = os.getloadavg()
        extra = {label: ("--no-figure-cache",) if args.no_figure_cache and _has_option(source, "--no-figure-cache")
                 else () for label, source in sources.items()}
        for label, source in sources.items():
            run_once(source, scratch, -1, extra[label])     # warms the caches; not timed
        runs = {label: [] for label in sources}
        loads = []
        for k in range(args.repeats):
            for label, source in sources.items():           # alternating
                runs[label].append(run_once(source, scratch, k, extra[label]))
                loads.append(os.getloadavg()[0])
        load_after = os.getloadavg()
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores, {args.repeats} warm runs each"
          + (", alternating" if len(sources) > 1 else ""))
    print(f"load average before {load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f}, during "
          f"{min(loads):.2f}-{max(loads):.2f}, after {load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f}")
    names = []
    for label in sources:
        for r in runs[label]:
            names += [n for n in r["stages"] if n not in names]
    header = f"  {'stage (s, median and IQR)':<34}" + "".join(f"{label:>22}" for label in sources)
    if len(sources) > 1:
        header += f"{'ratio':>8}"
    print(header)
    rows = [(n, {label: [r["stages"].get(n) for r in runs[label]] for label in sources}) for n in names]
    rows.append(("whole run (wall, process)", {label: [r["wall"] for r in runs[label]] for label in sources}))
    rows.append(("CPU (user+sys, with its workers)", {label: [r["cpu"] for r in runs[label]] for label in sources}))
    for name, per in rows:
        cells, medians = [], []
        for label in sources:
            ts = [t for t in per[label] if t is not None]
            if not ts:
                cells.append(f"{'-':>22}")
                medians.append(None)
                continue
            lo, med, hi = quartiles(ts)
            cells.append(f"{f'{med:.2f} ({lo:.2f}-{hi:.2f})':>22}")
            medians.append(med)
        line = f"  {name:<34}" + "".join(cells)
        if len(sources) > 1 and None not in medians and medians[1] > 0:
            line += f"{medians[0] / medians[1]:>8.2f}"
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
