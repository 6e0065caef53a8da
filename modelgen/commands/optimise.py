"""``python -m modelgen optimise``: the parameters of a thesis vehicle minimising J1-J4, with exact gradients."""

from __future__ import annotations

from pathlib import Path

from ..errors import ParameterError
from ..thesis.names import DESIGN_VEHICLES, ROADS
from ._common import add_format_argument, add_params_argument, emit_json, format_table, load_params, wrap

__all__ = ["NAME", "HELP", "METHODS", "add_arguments", "run", "parse_over"]

NAME = "optimise"
HELP = ("optimise a vehicle's parameters (damping, springs ...) for J1-J4 on the thesis's bump or step, "
        "with gradients from the generated sensitivities")

#: The scipy.optimize methods ``--method`` offers: :data:`modelgen.simulation.optimise.OPTIMISERS`, named again here
#: because that module imports scipy.optimize and parsing the command should not (tests/test_cli_imports.py
#: checks that the two agree).
METHODS = ("SLSQP", "L-BFGS-B")


def add_arguments(parser):
    parser.add_argument("--vehicle", type=int, default=1,
                        help=f"the vehicle to start from: {', '.join(map(str, DESIGN_VEHICLES))} (default 1; "
                             f"the controllers' gains are held fixed)")
    parser.add_argument("--over", action="append", metavar="NAME=LO:HI",
                        help="a parameter and its bounds, e.g. c_f=100:2000 (repeatable; default c_f and c_r "
                             "over 100:5000)")
    parser.add_argument("--objective", default="J1+J2+J3+J4",
                        help="a sum of J1, J2, J3, J4, peak_force, each optionally scaled (2*J1+J4); "
                             "default J1+J2+J3+J4")
    parser.add_argument("--constraint", action="append", metavar="METRIC<=BOUND",
                        help="e.g. J4<=0.5 (repeatable; SLSQP only)")
    parser.add_argument("--road", choices=tuple(ROADS), default="bump", help="the thesis's road (default bump)")
    parser.add_argument("--method", choices=METHODS, default="SLSQP", help="scipy.optimize method")
    parser.add_argument("--maxiter", type=int, default=50, help="most iterations (default 50)")
    parser.add_argument("--plot", metavar="FILE", help="draw the history (objective and parameters) to FILE (.png)")
    add_params_argument(parser)
    add_format_argument(parser)


def parse_over(items) -> dict:
    """``["c_f=100:2000", ...]`` as ``{"c_f": (100.0, 2000.0)}``; the bounds are checked by the optimiser."""
    if not items:
        return {"c_f": (100.0, 5000.0), "c_r": (100.0, 5000.0)}
    out = {}
    for item in items:
        name, sep, rng = item.partition("=")
        lo, colon, hi = rng.partition(":")
        if not sep or not colon or not name.strip():
            raise ParameterError(f"--over {item!r} is not NAME=LO:HI (e.g. c_f=100:2000)")
        try:
            out[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise ParameterError(f"--over {item!r}: the bounds {lo!r}, {hi!r} are not numbers") from None
        if name.strip() in list(out)[:-1]:
            raise ParameterError(f"--over names {name.strip()!r} twice")
    return out


def _plot(history, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    it = [h["iteration"] for h in history]
    names = list(history[0]["params"])
    fig, axes = plt.subplots(1 + len(names), 1, figsize=(6, 2 + 1.6 * len(names)), sharex=True)
    axes[0].plot(it, [h["objective"] for h in history], "o-")
    axes[0].set_ylabel("objective")
    for ax, n in zip(axes[1:], names):
        ax.plot(it, [h["params"][n] for h in history], "o-")
        ax.set_ylabel(n)
    axes[-1].set_xlabel("iteration")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(args) -> int:
    from ..thesis.damping import optimise_vehicle     # here, not at the top: parsing the command needs no scipy

    params = load_params(args)
    over = parse_over(args.over)
    if args.plot is not None and not Path(args.plot).parent.is_dir():
        raise ParameterError(f"--plot {args.plot!r}: the folder {str(Path(args.plot).parent)!r} does not exist")
    text = args.format == "text"

    def progress(entry):
        if text:
            values = ", ".join(f"{k} = {v:.6g}" for k, v in entry["params"].items())
            cons = "".join(f"; {k}: {v:.4g}" for k, v in entry["constraints"].items())
            print(wrap(f"iteration {entry['iteration']:3d}: {args.objective} = {entry['objective']:.6g} at "
                       f"{values}{cons} ({entry['simulations']} simulations)", rest="    "), flush=True)

    res = optimise_vehicle(args.vehicle, over, args.objective, constraints=tuple(args.constraint or ()),
                           road=args.road, method=args.method, maxiter=args.maxiter, progress=progress,
                           params=params)
    if args.plot is not None:
        _plot(res.history, Path(args.plot))
    if not text:
        emit_json({"vehicle": args.vehicle, "road": args.road, "objective": args.objective,
                   "method": args.method, "over": {k: list(v) for k, v in over.items()}, "optimum": res.params,
                   "fun": res.fun, "gradient": res.jac, "constraints": res.constraints or {},
                   "success": res.success, "message": res.message, "iterations": res.nit,
                   "simulations": res.simulations, "history": res.history, "plot": args.plot})
        return 0
    print()
    print(wrap(f"Vehicle {args.vehicle} on the {args.road}: {res.message} after {res.nit} iterations and "
               f"{res.simulations} simulations (each with {len(over)} sensitivities)."))
    rows = [[k, f"{over[k][0]:g}", f"{over[k][1]:g}", f"{params[k]:.6g}", f"{v:.6g}", f"{res.jac[k]:.3e}"]
            for k, v in res.params.items()]
    print(format_table(["parameter", "lower", "upper", "start", "optimum", "d objective / d p"], rows))
    print(wrap(f"{args.objective} = {res.fun:.6g} at the optimum, {res.history[0]['objective']:.6g} at the "
               f"start."))
    for k, v in (res.constraints or {}).items():
        print(wrap(f"constraint {k}: {v:.6g}"))
    if args.plot is not None:
        print(wrap(f"history drawn to {args.plot}"))
    return 0
