"""The one way to simulate: :func:`simulate`, its table of methods, batches on all cores, and a reduction for them."""

from __future__ import annotations

import os
from collections.abc import Mapping

import numpy as np

from ..errors import ParameterError, ShapeError, SimulationError
from ..linear.controllers import ControllerDesign, LinearController
from ..linear.system import LinearSystem
from ..parameters import ParameterSet, accepted_rows
from .backends import as_backend
from .implicit import Implicit
from .lanes import LANES, MAX_BLOCKS, MIN_LANES, lane_groups, _run_grouped
from .linear import Linear, LinearModel
from .methods import AdaptiveKuttaMerson, FixedStep
from .problem import Problem, prepare
from .threads import run_tasks
from ..results import SimulationResult
from ..validation import positive_int

__all__ = ["METHODS", "simulate", "simulate_batch", "summary"]

#: The integration methods by name (as scipy's ``solve_ivp`` has its table): each refuses the options it does not take.
METHODS = {
    "rk4": FixedStep("rk4", 4),
    "kutta-merson": FixedStep("kutta-merson", 5),
    "kutta-merson-adaptive": AdaptiveKuttaMerson(),
    "radau": Implicit("radau"),
    "bdf": Implicit("bdf"),
    "linear": Linear(),
}


def _method(method):
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"unknown `method` {method!r} (known: {', '.join(METHODS)})")
    return METHODS[method]


def _problem(model, road, t_end, *, dt, method, controller, params, x0, xc0, outputs, backend, options) -> Problem:
    m = _method(method)
    if isinstance(controller, ControllerDesign):
        controller = controller.at(params)
    if isinstance(model, LinearSystem):
        if backend not in (None, "numpy"):
            raise ParameterError("a LinearSystem runs on the numpy backend only")
        b = LinearModel(model)
    else:
        b = as_backend(model, backend, default=m.default_backend)
    m.check_backend(b.backend)
    return prepare(b, m, road, t_end, dt=dt, controller=controller, params=params, x0=x0, xc0=xc0,
                   outputs=outputs, options=options)


class _Prepared:
    """:func:`_problem` for the runs of a batch or a sweep, each distinct road, controller and initial state prepared once.

    Runs that share those (the same objects) and differ in their parameters alone take the first one's
    :class:`Problem` with their own parameters, validated (:meth:`Problem.with_params`): everything else
    :func:`prepare` checks is the same for them. A controller design is prepared for each run, its controller
    depending on the run's parameters.
    """

    def __init__(self, model, t_end, *, dt, method, outputs, options):
        self.model, self.t_end, self.dt, self.method = model, t_end, dt, method
        self.outputs, self.options = outputs, options
        self._made = {}                 # holds the objects of its keys, so that their ids stay theirs

    def problem(self, params, controller, road, x0, xc0, checked=False, shared=False) -> Problem:
        """The run's Problem; ``checked``: ``params`` is a parameter vector the parameter check has accepted already
        (a sweep's table is checked at once), used as it is. ``shared`` (with ``checked``): the one Problem of this
        road, controller and initial state, prepared with the default parameters, which ``with_vector(params)``
        makes this run's."""
        make = lambda p: _problem(self.model, road, self.t_end, dt=self.dt, method=self.method, controller=controller,
                                  params=p, x0=x0, xc0=xc0, outputs=self.outputs, backend=None,
                                  options=dict(self.options))
        if isinstance(controller, ControllerDesign):
            return make(params)
        key = (id(road), id(controller), id(x0), id(xc0))
        hit = self._made.get(key)
        if hit is not None:
            if checked:
                return hit[0] if shared else hit[0].with_vector(params)
            return hit[0].with_params(params)
        q = make(None if checked else params)   # a checked vector: the rest is prepared with the defaults
        self._made[key] = (q, road, controller, x0, xc0)
        if checked:
            return q if shared else q.with_vector(params)
        return q


def simulate(model, road, t_end, *, dt=None, method="rk4", controller=None, params=None, x0=None, xc0=None,
             outputs=None, backend=None, sensitivities=None, **options) -> SimulationResult:
    """Simulate a model over a road (or any disturbance) for ``t_end`` seconds.

    Parameters
    ----------
    model : str, Model, CompiledModel, NumpyModel or LinearSystem
        A registered model name (``"vehicle7dof"``), a sympy model, a loaded
        backend, or (method ``"linear"``) a linear plant.
    road : SlantedBump, Step, SampledRoad, SampledInput, FunctionInput or None
        The disturbance, evaluated at every stage. A road (``SlantedBump``,
        ``Step``, ``SampledRoad``) gives the model's road inputs the rates of
        the heights under the tyres (lf, lr, rf, rr) and sets its road-height
        states (each a state whose derivative is a road input) to the heights,
        not integrated; a model whose road inputs are not such rates is refused
        it. A ``SampledInput`` or ``FunctionInput`` gives the inputs as they are
        (heights, forces, anything). ``None``: every disturbance input zero.
    t_end : float
        End time, s (> 0).
    dt : float
        The fixed step (``"rk4"``, ``"kutta-merson"``, ``"linear"``), the output
        interval (``"kutta-merson-adaptive"``; optional for ``"radau"`` and
        ``"bdf"``), s. ``t_end`` need not be a multiple: the last step is
        shortened to end on it.
    method : str
        A key of :data:`METHODS`: ``"rk4"``, ``"kutta-merson"`` (the thesis's,
        section 4.2), ``"kutta-merson-adaptive"``, ``"radau"``, ``"bdf"``
        (implicit, with the generated Jacobian: the hydraulic vehicle), or
        ``"linear"`` (the linearisation, on the numpy backend). A switching
        damper is discontinuous: use a fixed step, which evaluates the
        switching law at every stage.
    controller : LinearController or ControllerDesign, optional
        ``y = M x, xc' = Ac xc + Bc y, u = -(Cc xc + Dc y)``, run inside the
        loop; none means ``u = 0``.
    params : ParameterSet, dict of changes, or array (n_p,), optional
    x0, xc0 : array or dict, optional
        Initial model and controller states (zeros; road heights are set from the road): arrays in the
        states' order, or ``{state name: value}`` with the others at zero (``x0={"z": 0.02}``).
    outputs : sequence of str, optional
        Which model outputs to record (all by default; ``()`` for none). The
        control inputs are always recorded, under their names.
    backend : {None, "c", "numpy"}
        ``None``: what ``model`` is, else the method's default (compiled C;
        numpy for ``"linear"``).
    sensitivities : sequence of str, optional
        Parameter names ``p_k``: the forward sensitivities ``dx/dp_k`` are
        integrated alongside the states by the same fixed-step method
        (``"rk4"``, ``"kutta-merson"``), from the symbolic Jacobians, and
        returned in ``result.sensitivities[p_k]`` (states, recorded outputs and
        control inputs by name). A LinearController's gains are held fixed
        (:data:`~modelgen.simulation.sensitivities.CONTROLLER_GAINS`); a
        :class:`~modelgen.linear.controllers.ControllerDesign`'s dependence
        on the parameters is included; a
        switching damper's are the sensitivities of the piecewise-smooth flow,
        without jump terms (:class:`~modelgen.symbolic.sensitivity.SensitivityModel`).
    **options
        The method's own (see each in :data:`METHODS`): ``record_every``,
        ``max_steps``, ``blowup``, ``rtol``, ``atol``, ``h_min``,
        ``discretisation``, ``max_substeps``. An option the method does not
        take is refused.

    Returns
    -------
    SimulationResult
        ``t``, ``states`` (model then controller states), ``outputs``, the
        fixed ``stats`` (method, backend, steps, rejected, nfev, njev,
        seconds) and ``info``.

    Raises
    ------
    ParameterError, ShapeError
        For unacceptable input, before anything runs.
    SimulationError
        When the simulation fails numerically, naming the time and the state.
    """
    if sensitivities is not None:
        from .sensitivities import simulate_sensitivities      # sympy: only when sensitivities are asked for
        return simulate_sensitivities(_method(method), model, road, t_end, sensitivities, dt=dt,
                                      controller=controller, params=params, x0=x0, xc0=xc0, outputs=outputs,
                                      backend=backend, options=options)
    problem = _problem(model, road, t_end, dt=dt, method=method, controller=controller, params=params, x0=x0,
                       xc0=xc0, outputs=outputs, backend=backend, options=options)
    return problem.method.run(problem)


def _broadcast(name, value, n, single):
    if single(value):
        return [value] * n
    seq = list(value)
    if len(seq) == 1:
        return seq * n
    if len(seq) != n:
        raise ShapeError(f"`{name}` has {len(seq)} entries for a batch of {n}")
    return seq


def _checked_table(backend, ps):
    """The batch's parameter vectors checked as one table, as :meth:`Backend.parameter_vector` checks each (finite,
    and where the backend's catalogue names its parameters, every rule and bound: :func:`~modelgen.parameters.accepted_rows`), or
    ``None``: not all float vectors of the model's size, or one refused. Each run is then checked alone, and the
    first refused one's error names it, as without this table.

    Checking 128 runs' vectors one by one took 30-250 us each, before any run could start.
    """
    n_p = getattr(backend, "n_p", None)
    if n_p is None or len(ps) < 2 or not all(isinstance(p, np.ndarray) and p.dtype.kind == "f" and p.shape == (n_p,)
                                             for p in ps):
        return None
    table = np.array(ps, dtype=np.float64)
    if not np.isfinite(table).all():
        return None
    catalogue = backend.catalogue
    if catalogue is not None:
        if set(catalogue) != set(backend.parameter_names):
            return None
        if not accepted_rows(catalogue, backend.parameter_names, table).all():
            return None
    table.setflags(write=False)         # its rows are the runs' vectors as they are (Problem.with_vector(copy=False))
    return list(table)


def _is_road(value):
    return value is None or hasattr(value, "c_parameters") or hasattr(value, "inputs")


def _initial_states(name, value):
    """``None``, one state (1-D, or a mapping by state name) for every run, or a list of one per run (a 2-D array's
    rows, or a list of states)."""
    if value is None or isinstance(value, Mapping):
        return value
    if isinstance(value, (list, tuple)) and value and any(isinstance(v, Mapping) for v in value):
        return [v if isinstance(v, Mapping) else _initial_states(name, v) for v in value]   # one per run
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.ndim not in (1, 2):
        raise ParameterError(f"`{name}` must be one initial state for every run or one per run (an array of shape "
                             f"(n,) or (N, n), a dict by state name or a list of them); got {type(value).__name__}")
    return arr if arr.ndim == 1 else list(arr)


def simulate_batch(model, roads, t_end, *, dt=None, params=None, controllers=None, reduce=None, workers=None,
                   method="rk4", backend=None, sensitivities=None, vectorise=True, x0=None, xc0=None,
                   **options) -> list:
    """Many simulations in one call, spread over the cores: one per parameter set, controller or road.

    Parameters
    ----------
    model, t_end, dt, method, backend, **options
        As for :func:`simulate` (the same for every run).
    roads : road or sequence of roads
    params : None, ParameterSet, dict, array (n_p,) or (N, n_p), or sequence of these
    controllers : None, LinearController, or sequence of them
        Lists of length 1 and single values are used for every run; the
        other lists must all have the batch's length N.
    reduce : callable, optional
        ``reduce(result) -> anything``, applied as each run ends (so only what
        it returns is kept); :func:`summary` makes one. The compiled backend's
        runs are reduced in the calling thread as their task ends, while the
        worker threads run the next (a reduction is Python that holds the GIL:
        in the workers, each would take it from the other's).
    workers : int, optional
        Threads (default: the number of CPUs). The compiled loop releases
        the GIL, so the threads run on all cores. They are kept from one
        batch to the next (:func:`~modelgen.simulation.threads.run_tasks`).
    sensitivities : sequence of str, optional
        As for :func:`simulate`: every run carries the sensitivities to these parameters.
    x0, xc0 : array_like, optional
        As for :func:`simulate`: one initial state (shape ``(n,)``, or a dict by state name) for every
        run, or one per run (shape ``(N, n)``, or a list of states).
    vectorise : bool
        Run the fixed-step runs of the compiled backend through the batch kernel, 3 to
        :data:`~modelgen.simulation.lanes.LANES` at a time in lock-step (runs that share
        the time grid, recording, road kind and controller sizes;
        :func:`~modelgen.simulation.lanes.lane_groups`), up to ``MAX_BLOCKS`` such blocks a
        call, the calls smaller towards the batch's end so that the threads end together
        (:func:`~modelgen.simulation.lanes.call_sizes`). Its results are the
        scalar loop's, bit for bit. ``False`` runs every simulation with the scalar loop.
        The runs of one block share their record's arrays (each result's are views of its
        lane), which the record pool (:mod:`~modelgen.simulation.records`) reuses once every
        view of them is gone.

    Returns
    -------
    list
        One entry per run, in order.

    Raises
    ------
    ParameterError, ShapeError
        If any run's input is unacceptable: every run is validated before any runs.
    SimulationError
        If a run fails; the message says which.
    """
    m = _method(method)
    b = LinearModel(model) if isinstance(model, LinearSystem) else as_backend(model, backend, m.default_backend)
    if not isinstance(vectorise, (bool, np.bool_)):
        raise ParameterError(f"`vectorise` must be True or False (got {vectorise!r})")
    if workers is not None:
        workers = positive_int("workers", workers)
    is_params = lambda v: (v is None or isinstance(v, (ParameterSet, dict))
                           or (isinstance(v, np.ndarray) and v.ndim == 1))
    if isinstance(params, np.ndarray) and params.ndim == 2:
        params = list(params)
    is_ctrl = lambda v: v is None or isinstance(v, (LinearController, ControllerDesign))
    is_state = lambda v: v is None or isinstance(v, Mapping) or (isinstance(v, np.ndarray) and v.ndim == 1)
    x0, xc0 = _initial_states("x0", x0), _initial_states("xc0", xc0)
    inputs = (("params", params, is_params), ("controllers", controllers, is_ctrl), ("roads", roads, _is_road),
              ("x0", x0, is_state), ("xc0", xc0, is_state))
    for name, value, single in inputs:
        if not single(value) and not isinstance(value, (list, tuple)):
            raise ParameterError(f"`{name}` must be one value or a list of them (got {type(value).__name__})")
    sizes = [len(v) for _, v, single in inputs if not single(v)]
    # one road, controller and initial state for every run (a value, or a list of one)
    alike = all(single(v) or len(v) == 1 for name, v, single in inputs if name != "params")
    n = max(sizes) if sizes else 1
    ps = _broadcast("params", params, n, is_params)
    cs = _broadcast("controllers", controllers, n, is_ctrl)
    rs = _broadcast("roads", roads, n, _is_road)
    x0s = _broadcast("x0", x0, n, is_state)
    xc0s = _broadcast("xc0", xc0, n, is_state)
    outputs = options.pop("outputs", None)
    if sensitivities is not None:                   # refused before any run, as every other input
        from .sensitivities import simulate_sensitivities
        from ..symbolic.sensitivity import check_sensitivity_parameters
        sensitivities = check_sensitivity_parameters(sensitivities, b.parameter_names, b.name)
        if not isinstance(m, FixedStep) or isinstance(m, AdaptiveKuttaMerson):
            raise ParameterError(f"`sensitivities` are integrated by the fixed-step methods ('rk4', "
                                 f"'kutta-merson'), not by {m.name!r}")
    prepared = _Prepared(b, t_end, dt=dt, method=method, outputs=outputs, options=options)
    vectors = _checked_table(b, ps)
    if vectors is not None and not any(isinstance(c, ControllerDesign) for c in (cs[:1] if alike else cs)):
        # every input checked now (the table at once, each road, controller and state once): a run's Problem is
        # its shared one with its own vector, made where it runs, not here before the first run can start
        if alike:
            problems = [prepared.problem(vectors[0], cs[0], rs[0], x0s[0], xc0s[0], checked=True, shared=True)] * n
        else:
            problems = [prepared.problem(p, c, r, x, xc, checked=True, shared=True)
                        for p, c, r, x, xc in zip(vectors, cs, rs, x0s, xc0s)]
        problem_of = lambda i: problems[i].with_vector(vectors[i], copy=False)
    else:
        problems = [prepared.problem(p, c, r, x, xc) for p, c, r, x, xc in zip(ps, cs, rs, x0s, xc0s)]
        problem_of = problems.__getitem__

    stop = np.zeros(1, dtype=np.int32)         # Ctrl-C sets it; every compiled run polls it

    def run(i):
        if sensitivities is None:
            q = problem_of(i)
            return q.method.run(q, stop)
        return simulate_sensitivities(m, model, rs[i], t_end, sensitivities, dt=dt, controller=cs[i], params=ps[i],
                                      x0=x0s[i], xc0=xc0s[i], outputs=outputs, backend=backend, options=options,
                                      stop=stop)

    def task(idx):
        if len(idx) >= MIN_LANES:
            values = _run_grouped([problem_of(i) for i in idx], stop)
        else:
            try:
                values = [run(idx[0])]
            except (SimulationError, KeyboardInterrupt) as exc:
                values = [exc.with_traceback(None)]     # its frames would hold the run's record in a cycle
        out = []
        for i, value in zip(idx, values):
            if isinstance(value, KeyboardInterrupt):
                raise value
            if isinstance(value, SimulationError):
                raise SimulationError(f"run {i} of the batch: {value}") from None
            if isinstance(value, BaseException):
                raise value
            out.append((i, value))
        return out

    def measured(out):
        return [(i, reduce(value)) for i, value in out] if reduce is not None else out

    threads = workers or os.cpu_count() or 1
    if vectorise and sensitivities is None and b.backend == "c":
        tasks = lane_groups(problems, per_call=LANES * MAX_BLOCKS, threads=threads)
    else:
        tasks = [[i] for i in range(n)]
    if b.backend != "c":
        return [v for idx in tasks for _, v in measured(task(idx))]
    # compiled runs go to worker threads even when there is one task: this thread waits in slices, so Ctrl-C reaches
    # it, and reduces each task's runs as the task ends
    results = [None] * n

    def keep(k, out):
        for i, value in measured(out):
            results[i] = value

    if reduce is None:                  # nothing to do as the tasks end: this thread sleeps until they have
        for k, out in enumerate(run_tasks(tasks, task, threads, stop)):
            keep(k, out)
    else:
        run_tasks(tasks, task, threads, stop, done=keep)
    return results


def summary(names):
    """A ``reduce`` for :func:`simulate_batch`: peak absolute value and integral of the square of each named quantity.

    Returns ``{"peak": {name: max |v|}, "integral_sq": {name: integral of v^2 dt}}``
    (trapezoidal rule on the recorded times). The thesis's metrics belong
    to :mod:`modelgen.thesis.metrics`; this is the raw part.
    """
    names = tuple(names)

    def reduce(result: SimulationResult) -> dict:
        peak, isq = {}, {}
        for n in names:
            v = np.asarray(result[n])
            peak[n] = float(np.max(np.abs(v)))
            isq[n] = float(np.trapezoid(v * v, result.t))
        return {"peak": peak, "integral_sq": isq}

    return reduce
