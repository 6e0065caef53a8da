"""``python -m modelgen sweep tau|omega``: percent of the ideal actuator's improvement against the actuator's speed (section 5.2)."""

from __future__ import annotations

from ..thesis.sweeps import DEFAULT_POINTS, QUANTITIES, SWEEPS, run_sweep
from ._common import emit_json

__all__ = ["NAME", "HELP", "add_arguments", "run"]

NAME = "sweep"
HELP = ("sweep vehicle 4's actuator over the slanted bump: first-order tau_h 0.01-1 s ('tau') or second-order "
        "omega_n 0.5-20 Hz, zeta = 1 ('omega'); percent of the ideal actuator's improvement (Figures 5.5-5.11)")


def _points(text):
    try:
        n = int(text)
    except ValueError:
        n = None
    if n is None or n < 2:
        import argparse
        raise argparse.ArgumentTypeError(f"must be an integer of at least 2 (got {text!r})")
    return n


def add_arguments(parser):
    parser.add_argument("kind", metavar="tau|omega", choices=tuple(SWEEPS),
                        help="the sweep: 'tau' (first-order time constant) or 'omega' (second-order natural frequency)")
    parser.add_argument("--points", type=_points, default=DEFAULT_POINTS, metavar="N",
                        help=f"number of log-spaced sweep points, at least 2 (default {DEFAULT_POINTS})")
    parser.add_argument("--gains", choices=("thesis", "computed"), default="thesis",
                        help="vehicle 4's gains: Appendix B's printed ones (default) or computed")
    parser.add_argument("--format", choices=("text", "json"), default="text", help="output format (default: text)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def run(args) -> int:
    result = run_sweep(args.kind, points=args.points, gains=args.gains, progress=not args.no_progress)
    if args.format == "json":
        emit_json(result.as_dict())
        return 0
    spec = SWEEPS[args.kind]
    print(f"Sweep: {spec['description']}")
    print(f"vehicle 4 ({result.gains} gains) on the slanted bump; compiled RK4, dt = {1e3 * result.dt:g} ms, "
          f"{result.info['runs']} runs in {result.info['seconds']:.2f} s")
    print("percent of the ideal actuator's improvement = 100 (passive - actuated) / (passive - ideal), "
          "passive = vehicle 1, ideal = vehicle 4")
    head = "tau_h (s)" if args.kind == "tau" else "omega_n (Hz)"
    names = [q.replace("peak ", "") if q.startswith("peak") else q for q in QUANTITIES]
    print(f"{head:>12s}" + "".join(f"{n:>9s}" for n in names))
    for rec in result.records():
        value = rec["tau_h_s" if args.kind == "tau" else "omega_n_hz"]
        print(f"{value:12.4g}" + "".join(f"{rec[q]:9.1f}" for q in QUANTITIES))
    return 0
