"""``python -m modelgen sweep tau|omega|params``: the actuator sweeps of section 5.2, and parameter sweeps of any vehicle
or model of one's own."""

from __future__ import annotations

import argparse
import contextlib
from dataclasses import dataclass
import difflib
import math
import sys

import numpy as np

from ..errors import ParameterError
from ..thesis.names import DEFAULT_POINTS, SWEEPS
from ._common import emit_json, wrap

__all__ = ["NAME", "HELP", "add_arguments", "run", "parse_grid", "parse_vary", "parse_state"]

NAME = "sweep"
HELP = ("sweep vehicle 4's actuator over the slanted bump: first-order tau_h 0.01-1 s ('tau') or second-order "
        "omega_n 0.5-20 Hz, zeta = 1 ('omega'), percent of the ideal actuator's improvement (Figures 5.5-5.11); "
        "or any vehicle's or own model's parameters over a grid or random samples ('params'), embedded or on a Dask "
        "cluster")

#: The designs of ``--samples``: Latin hypercube (default), independent uniform, independent normal.
DESIGNS = ("lhs", "uniform", "normal")
#: The roads of ``sweep params``: the thesis's two road cases, and none (``--model`` only).
ROADS = ("bump", "step", "none")
#: ``sweep params --model``'s step when ``--dt`` is not given, s.
MODEL_DT = 1e-3


def _points(text):
    try:
        n = int(text)
    except ValueError:
        n = None
    if n is None or n < 2:
        raise argparse.ArgumentTypeError(f"must be an integer of at least 2 (got {text!r})")
    return n


def _split(text, option):
    name, sep, spec = text.partition("=")
    if not sep or not name.strip() or not spec.strip():
        raise ParameterError(f"{option} {text!r}: expected NAME=SPEC")
    return name.strip(), spec.strip()


def _number(text, option):
    try:
        value = float(text)
    except ValueError:
        raise ParameterError(f"{option}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ParameterError(f"{option}: {text!r} is not finite")
    return value


def parse_grid(specs) -> dict:
    """``["k_f=10000:20000:11", "c_f=200,400,800"]`` as a grid: ``LO:HI:N`` is N evenly spaced values, or a list.

    Raises
    ------
    ParameterError
        For a malformed spec, a count below 1, or a parameter given twice.
    """
    grid = {}
    for text in specs:
        name, spec = _split(text, "--grid")
        if name in grid:
            raise ParameterError(f"--grid: {name!r} is given twice")
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ParameterError(f"--grid {text!r}: expected NAME=LO:HI:N or NAME=V1,V2,...")
            lo, hi = (_number(p, f"--grid {name}") for p in parts[:2])
            try:
                count = int(parts[2])
            except ValueError:
                count = 0
            if count < 1:
                raise ParameterError(f"--grid {text!r}: N must be a positive integer (got {parts[2]!r})")
            grid[name] = np.linspace(lo, hi, count)
        else:
            grid[name] = np.array([_number(p, f"--grid {name}") for p in spec.split(",")])
    return grid


def parse_vary(specs, value, design: str) -> dict:
    """``["k_f=10%", "c_f=200:800"]`` as design bounds: ``P%`` about the base value ``value(name)``, or ``LO:HI``.

    For ``design='normal'`` only ``P%`` is accepted: a normal of the base
    value as mean and P% of it as standard deviation. For ``'lhs'`` and
    ``'uniform'`` ``P%`` is the range ``value (1 -+ P/100)``.
    """
    out = {}
    for text in specs:
        name, spec = _split(text, "--vary")
        if name in out:
            raise ParameterError(f"--vary: {name!r} is given twice")
        if spec.endswith("%"):
            share = _number(spec[:-1], f"--vary {name}") / 100.0
            if share <= 0:
                raise ParameterError(f"--vary {text!r}: the share must be positive")
            v = value(name)
            out[name] = (v, abs(v) * share) if design == "normal" else (v - abs(v) * share, v + abs(v) * share)
        else:
            if design == "normal":
                raise ParameterError(f"--vary {text!r}: the normal design takes NAME=P% (the standard deviation)")
            parts = spec.split(":")
            if len(parts) != 2:
                raise ParameterError(f"--vary {text!r}: expected NAME=P% or NAME=LO:HI")
            out[name] = tuple(_number(p, f"--vary {name}") for p in parts)
    return out


def parse_state(specs, names, option="--x0", whose="the model") -> dict:
    """``["z=0.02", "phi=0.01"]`` as the initial states given, ``{state: value}`` in the order given, each a state of
    the model's ``names`` (the states not given start at zero). ``option`` and ``whose`` name the flag and what
    has the states in the messages (``"--xc0"``, ``"the controller"``).

    Raises
    ------
    ParameterError
        For a malformed spec, a name the model's states do not have, a value that is not a finite number, or a
        state given twice.
    """
    names = list(names)
    given = {}
    for text in specs:
        name, spec = _split(text, option)
        if name not in names:
            lower = {n.lower(): n for n in names}
            close = difflib.get_close_matches(name.lower(), list(lower), n=1)
            hint = f"; did you mean {lower[close[0]]!r}?" if close else ""
            raise ParameterError(f"{option}: {whose} has no state {name!r}{hint} (its states: {', '.join(names)})")
        if name in given:
            raise ParameterError(f"{option}: {name!r} is given twice")
        given[name] = _number(spec, f"{option} {name}")
    return given


def _actuator_arguments(p):
    p.add_argument("--points", type=_points, default=DEFAULT_POINTS, metavar="N",
                   help=f"number of log-spaced sweep points, at least 2 (default {DEFAULT_POINTS})")
    p.add_argument("--gains", choices=("thesis", "computed"), default="thesis",
                   help="vehicle 4's gains: Appendix B's printed ones (default) or computed")
    p.add_argument("--format", choices=("text", "json"), default="text", help="output format (default: text)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


def _params_arguments(p):
    from ..simulation.cluster import CONNECT_TIMEOUT

    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--vehicle", type=int, metavar="N", help="the thesis's vehicle, 1-8")
    which.add_argument("--model", metavar="FILE.py:FACTORY",
                       help="your own model instead: FILE.py:FACTORY or package.module:FACTORY (FACTORY() returns a "
                            "modelgen.Model), or a registered model's name; needs --metric")
    p.add_argument("--road", choices=ROADS, default=None,
                   help="the thesis's road case, or none (no disturbance: every road input zero; --model only); "
                        "default: bump, or none for a model without road inputs")
    p.add_argument("--t-end", type=float, default=None, metavar="S",
                   help="--model: seconds simulated (default: the road case's length; needed with --road none)")
    p.add_argument("--dt", type=float, default=None, metavar="S",
                   help=f"--model: the fixed step, or the adaptive methods' output interval (default {MODEL_DT:g} s)")
    p.add_argument("--method", default=None, metavar="NAME",
                   help="--model: the integration method, a name modelgen.simulate takes (default rk4)")
    p.add_argument("--gains", choices=("thesis", "computed"),
                   help="the controller's gains (default: computed for 2-4, the thesis's for 8); the controller is "
                        "designed once at the base parameters and held fixed over the sweep")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=LO:HI:N",
                   help="a grid axis: N values from LO to HI, or NAME=V1,V2,...; repeat for a full factorial")
    p.add_argument("--samples", type=int, metavar="N", help="N random runs over the --vary ranges")
    p.add_argument("--seed", type=int, default=0, help="the seed of --samples (default 0)")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=P%",
                   help="a sampled parameter: P%% about its base value, or NAME=LO:HI; repeat for more")
    p.add_argument("--design", choices=DESIGNS, default="lhs",
                   help="how --samples draws: Latin hypercube (default), uniform, or normal (P%% is the std)")
    p.add_argument("--x0", action="append", default=[], metavar="STATE=VALUE",
                   help="an initial state of every run, e.g. z=0.02 (the body 2 cm up), by the model's state names "
                        "(the 7-DOF car's: phid thd phi theta z zd z1 z1d ... z4d; the road heights z_lf ... z_rr "
                        "are the road's); the others at rest; repeat for more")
    p.add_argument("--xc0", action="append", default=[], metavar="STATE=VALUE",
                   help="an initial state of the controller of every run, by its state names (vehicles 4 and 8: "
                        "the observer's estimates, e.g. z'_hat=0.02); the others 0; repeat for more")
    p.add_argument("--metric", action="append", default=None, metavar="NAME",
                   help="a metric to measure (default: peak_force, J1, J2, J3, J4), or peak:NAME, rms:NAME or "
                        "final:NAME of any state, control input or output (e.g. peak:z); repeat for more")
    p.add_argument("--chunk", type=int, metavar="N", help="runs per task (default: 16 tasks per thread, at most 1000 runs each)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS (tcp://host:8786)")
    where.add_argument("--local-cluster", type=int, metavar="WORKERS",
                       help="run on a local Dask cluster of WORKERS processes (one thread each)")
    p.add_argument("--connect-timeout", type=float, default=CONNECT_TIMEOUT, metavar="S",
                   help=f"seconds to wait for --scheduler to answer (default {CONNECT_TIMEOUT:g})")
    p.add_argument("--out", metavar="PATH", help="also write the table to this Parquet file")
    p.add_argument("--figure", metavar="PNG", help="also draw the table (heat map of a grid, pair plot of samples)")
    p.add_argument("--figure-metric", default=None, metavar="NAME",
                   help="the figure's metric (default: the first measured, peak_force for a vehicle)")
    p.add_argument("--format", choices=("text", "json"), default="text", help="output format (default: text)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (shown on a terminal otherwise)")


def add_arguments(parser):
    kinds = parser.add_subparsers(dest="kind", metavar="tau|omega|params")
    kinds.required = True
    for kind, spec in SWEEPS.items():
        _actuator_arguments(kinds.add_parser(kind, help=spec["description"], description=spec["description"]))
    text = ("sweep a vehicle's parameters, or those of a model of your own (--model): a full-factorial --grid, or "
            "--samples over --vary ranges")
    _params_arguments(kinds.add_parser("params", help=text, description=text))


def run(args) -> int:
    return _run_params(args) if args.kind == "params" else _run_actuator(args)


def _run_actuator(args) -> int:
    from ..thesis.sweeps import QUANTITIES, run_sweep     # here, not at the top: parsing needs no sympy or scipy

    result = run_sweep(args.kind, points=args.points, gains=args.gains,
                       progress=not args.no_progress and sys.stderr.isatty())
    if args.format == "json":
        emit_json(result.as_dict())
        return 0
    spec = SWEEPS[args.kind]
    print(wrap(f"Sweep: {spec['description']}"))
    print(wrap(f"vehicle 4 ({result.gains} gains) on the slanted bump; compiled RK4, dt = {1e3 * result.dt:g} ms, "
               f"{result.info['runs']} runs in {result.info['seconds']:.2f} s"))
    print(wrap("percent of the ideal actuator's improvement = 100 (passive - actuated) / (passive - ideal), "
               "passive = vehicle 1, ideal = vehicle 4"))
    head = "tau_h (s)" if args.kind == "tau" else "omega_n (Hz)"
    names = [q.replace("peak ", "") if q.startswith("peak") else q for q in QUANTITIES]
    print(f"{head:>12s}" + "".join(f"{n:>9s}" for n in names))
    for rec in result.records():
        value = rec["tau_h_s" if args.kind == "tau" else "omega_n_hz"]
        print(f"{value:12.4g}" + "".join(f"{rec[q]:9.1f}" for q in QUANTITIES))
    return 0


def _design(args, case):
    from ..simulation.designs import LatinHypercube, Normal, Uniform

    if args.grid and (args.samples is not None or args.vary):
        raise ParameterError("give either --grid, or --samples with --vary, not both")
    if args.grid:
        return parse_grid(args.grid)
    if args.samples is None:
        raise ParameterError("nothing to sweep: give --grid NAME=LO:HI:N, or --samples N with --vary NAME=P%")
    if args.samples < 1:
        raise ParameterError(f"--samples must be a positive number of runs (got {args.samples})")
    if not args.vary:
        raise ParameterError("--samples needs at least one --vary NAME=P% (or NAME=LO:HI)")
    bounds = parse_vary(args.vary, case.value, args.design)
    kind = {"lhs": LatinHypercube, "uniform": Uniform, "normal": Normal}[args.design]
    return kind(bounds, n=args.samples, seed=args.seed)


@dataclass(frozen=True, eq=False)
class _OwnCase:
    """``sweep params --model``: a model of the user's own, run as :class:`~modelgen.thesis.vehicle_sweep.VehicleCase`
    runs a vehicle (the same ``value`` and ``sweep``), with no controller and the command's road, method and step."""

    spec: str
    road: str
    model: object
    base: object
    method: str
    dt: float
    t_end: float
    disturbance: object
    number = gains = controller = None

    @property
    def description(self) -> str:
        return f"{self.model.name} (from {self.spec})"

    def value(self, name: str) -> float:
        """The catalogue's default of parameter ``name``."""
        if name not in self.base:
            raise ParameterError(f"unknown parameter {name!r} of model {self.model.name!r} "
                                 f"(known: {', '.join(self.base)})")
        return float(self.base[name])

    def sweep(self, params, **options):
        from ..simulation.sweep import sweep

        frame = sweep(self.model, self.disturbance, self.t_end, dt=self.dt, params=params, method=self.method,
                      **options)
        frame.attrs.update({"road_case": self.road, "gains": None, "controller": None})
        return frame


def _own_case(args) -> _OwnCase:
    """The ``--model`` of ``sweep params`` as a case to sweep; its settings checked before the model is built."""
    for option, value in (("--gains", args.gains), ("--xc0", args.xc0)):
        if value:
            raise ParameterError(f"{option} applies to the thesis's vehicles; a model of your own runs without a "
                                 f"controller here")
    if not args.metric:
        raise ParameterError("--model: name the metrics to measure, --metric peak:NAME, rms:NAME or final:NAME of "
                             "any of its states, control inputs or outputs (the thesis's five are the vehicle's)")
    for option, value in (("--t-end", args.t_end), ("--dt", args.dt)):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ParameterError(f"{option} must be a positive number of seconds (got {value!r})")
    from ..codegen.render import road_state_indices
    from ..simulation.simulate import METHODS
    from ..symbolic.factories import model_from_spec
    from ..thesis.roadfit import road_case

    method = args.method or "rk4"
    if method not in METHODS:
        raise ParameterError(f"--method: unknown method {method!r} (known: {', '.join(METHODS)})")
    model = model_from_spec(args.model)
    # a road gives the rates of the heights under the tyres: for road inputs that road-height states integrate
    on_roads = bool(model.road_input_names) and all(i >= 0 for i in road_state_indices(model))
    road = args.road or ("bump" if on_roads else "none")
    dt = MODEL_DT if args.dt is None else args.dt
    if road != "none" and not on_roads:
        why = (f"the road inputs of {model.name!r} ({', '.join(model.road_input_names)}) are not the rates of "
               f"road-height states that integrate them, which is what a road gives" if model.road_input_names
               else f"model {model.name!r} has no road inputs")
        raise ParameterError(f"--road {road}: {why}; use --road none"
                             + (" (a sampled input is for the Python API: modelgen.SampledInput)"
                                if model.road_input_names else ""))
    if road == "none":
        if args.t_end is None:
            if args.road:
                raise ParameterError("--road none needs --t-end S: there is no road case to take the run's length from")
            raise ParameterError(f"--t-end: model {model.name!r} runs with no road (it has no road inputs that a road "
                                 f"moves), so there is no road case to take the run's length from; give --t-end S")
        disturbance, t_end = None, args.t_end
    else:
        case = road_case(road)
        disturbance, t_end = case.road, case.t_end if args.t_end is None else args.t_end
    return _OwnCase(args.model, road, model, model.catalogue.defaults(), method, dt, t_end, disturbance)


def _run_params(args) -> int:
    from ..simulation.backends import as_backend
    from ..simulation.problem import initial_state
    from ..simulation.simulate import METHODS
    from ..simulation.cluster import connect, kept_environment, local_cluster

    if args.vehicle is not None:
        for option, value in (("--t-end", args.t_end), ("--dt", args.dt), ("--method", args.method)):
            if value is not None:
                raise ParameterError(f"{option}: vehicle {args.vehicle} runs as its tables do (its method, step and "
                                     f"road case); to choose them, sweep a model with --model (a registered one, such as "
                                     f"vehicle7dof, or your own)")
        if args.road == "none":
            raise ParameterError("--road none: the thesis's vehicles run on its bump or its step")
        from ..thesis.vehicle_sweep import vehicle_case

        case = vehicle_case(args.vehicle, args.road or "bump", args.gains)
    else:
        case = _own_case(args)
    design = _design(args, case)
    x0 = states = given = None
    if args.x0:       # by the state names of the backend the sweep runs (the numpy model for the linear method)
        states = as_backend(case.model, None, METHODS[case.method].default_backend).state_names
        given = parse_state(args.x0, states)
        x0 = initial_state("x0", given, states)
    xc0 = cstates = cgiven = None
    if args.xc0:
        cstates = tuple(getattr(case.controller, "state_names", ()))
        if not cstates:
            raise ParameterError(f"--xc0: vehicle {case.number} ({case.description}) has no controller states to set")
        cgiven = parse_state(args.xc0, cstates, "--xc0", "the controller")
        xc0 = initial_state("xc0", cgiven, cstates)
    cluster = client = None
    local = args.local_cluster is not None and not args.scheduler
    # a local cluster's nanny that restarts a worker sets its variables in this process again
    with kept_environment() if local else contextlib.nullcontext():
        try:
            if args.scheduler:
                client = connect(args.scheduler, timeout=args.connect_timeout)
            elif local:
                cluster, client = local_cluster(args.local_cluster)
            frame = case.sweep(design, metrics=args.metric, client=client, chunk=args.chunk, out=args.out,
                               progress=False if args.no_progress else None, x0=x0, xc0=xc0)
        finally:
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
    if args.figure:
        from ..report.sweep_figures import sweep_figure
        sweep_figure(frame, args.figure_metric or frame.attrs["metrics"][0], args.figure)
    a = frame.attrs
    failed = int((frame["status"] != "ok").sum())
    if args.format == "json":
        records = [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in rec.items()}
                   for rec in frame.reset_index().to_dict(orient="records")]
        emit_json({"vehicle": case.number, "model": a["model"], "description": case.description, "road": case.road,
                   "gains": case.gains, "controller": a["controller"], "method": a["method"], "dt": a["dt"],
                   "t_end": a["t_end"],
                   "design": a["description"], "parameters": a["parameters"], "metrics": a["metrics"],
                   "x0": None if x0 is None else dict(zip(states, x0.tolist())),
                   "xc0": None if xc0 is None else dict(zip(cstates, xc0.tolist())),
                   "runs": a["runs"], "failed": failed, "seconds": a["seconds"], "where": a["where"],
                   "out": args.out, "records": records})
        return 0
    controller = f"; controller ({case.gains} gains) {a['controller']}" if a["controller"] else ""
    road = "with every road input zero" if case.road == "none" else f"on the {case.road}"
    whose = f"vehicle {case.number} ({case.description})" if case.number is not None else f"model {case.description}"
    print(f"Parameter sweep: {whose} {road}{controller}")
    print(f"method {a['method']}, dt = {1e3 * a['dt']:g} ms, t_end = {a['t_end']:g} s; {a['description']}")
    if given:                          # the states given, in their order; the others at rest
        print("initial state: " + ", ".join(f"{n} = {v!r}" for n, v in given.items()) + "; the others 0")
    if cgiven:
        print("initial controller state: " + ", ".join(f"{n} = {v!r}" for n, v in cgiven.items()) + "; the others 0")
    print(f"{a['runs']} runs in {a['seconds']:.2f} s ({a['where']}, {a['chunks']} chunks of up to {a['chunk']}); "
          f"{failed} failed" + (f"; written to {args.out}" if args.out else ""))
    shown = frame.drop(columns=["message"]) if failed == 0 else frame
    print(shown.to_string(max_rows=40, float_format=lambda v: f"{v:.6g}"))
    sys.stdout.flush()
    return 0
