"""One simulation's input, validated once for every method and backend, with one wording per rule."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..codegen.constants import MAX_CONTROLLER, ROAD_KINDS
from ..errors import ParameterError, ShapeError
from ..linear.controllers import LinearController
from ..validation import check_shape, finite_array, finite_float
from .roads import SampledInput, SampledRoad, on_wheelbase

__all__ = ["Problem", "prepare", "check_rise", "MAX_RECORD_BYTES", "MAX_STEPS"]

#: The most memory a run may record (states, inputs and outputs at the recorded steps), bytes.
MAX_RECORD_BYTES = 2 * 1024 ** 3
#: The default step limit of every method: more steps than this are refused before the run starts.
MAX_STEPS = 10_000_000


@dataclass(frozen=True, eq=False)
class Problem:
    """A simulation's input, validated and converted to read-only contiguous arrays: what every method runs.

    Attributes
    ----------
    model : Backend
    method : Method
    road : road, SampledInput, FunctionInput or None
    road_kind : int or None
        The generated C's road kind, when the disturbance is one the C reads.
    road_params : ndarray
    controller : LinearController or None
    M, Dc, Ac, Bc, Cc : ndarray
        The controller's matrices (empty for none).
    controller_states : tuple of str
    p : ndarray (n_p,)
    y0 : ndarray
        Initial model and controller states.
    t_end, dt : float
        ``dt`` is ``nan`` for a method that takes none.
    n_steps : int
        Intervals of ``dt`` up to ``t_end``; the last is shortened to end on ``t_end``.
    out_names : tuple of str
    out_index : ndarray of int64
    options : dict
        The method's options, each validated, defaults filled in.
    """

    model: object
    method: object
    road: object
    road_kind: int | None
    road_params: np.ndarray
    controller: LinearController | None
    M: np.ndarray
    Dc: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    controller_states: tuple
    p: np.ndarray
    y0: np.ndarray
    t_end: float
    dt: float
    n_steps: int
    out_names: tuple
    out_index: np.ndarray
    options: dict
    #: ``(the road as given, the positions of a and b in p)``, where it leaves its wheelbase to the model's a + b
    #: (``road`` then has that of ``p``)
    road_given: object = None

    @property
    def n_records(self) -> int:
        return 1 + -(-self.n_steps // self.options.get("record_every", 1))

    @property
    def record_bytes(self) -> int:
        """What the run records: its rows of time, states, inputs and outputs, in bytes."""
        return self.n_records * 8 * (1 + self.y0.size + self.model.n_u + self.out_index.size)

    def grid(self, k: int) -> float:
        """The end of interval ``k``: ``k dt``, and ``t_end`` for the last."""
        return self.t_end if k >= self.n_steps else k * self.dt

    def heights(self, t) -> np.ndarray:
        """The road heights under the tyres at ``t`` (for the model's road states)."""
        return np.asarray(self.road.heights(t), dtype=float)[:self.model.n_w]

    def inputs(self, t) -> np.ndarray:
        """The disturbance inputs ``w(t)``, ``(n_w,)`` or ``(n_w, len(t))``: zeros without a disturbance."""
        if self.road is None:
            return np.zeros((self.model.n_w,) + np.shape(t))
        return np.asarray(self.road.inputs(t), dtype=float)[:self.model.n_w]

    def control(self, x, xc):
        """``(u, xc')`` of the controller at model state ``x`` and controller state ``xc``: ``y = M x``,
        ``u = -(Cc xc + Dc y)``, ``xc' = Ac xc + Bc y`` (the C loop's ``control`` does the same)."""
        y = self.M @ x
        return -(self.Cc @ xc + self.Dc @ y), self.Ac @ xc + self.Bc @ y

    def with_params(self, params) -> "Problem":
        """The same problem with other parameters, validated as :func:`prepare` validates them (batches and sweeps
        prepare a run once and only its parameters for the others: nothing else :func:`prepare` checks depends on them)."""
        return self.with_vector(self.model.parameter_vector(params))

    def with_vector(self, p, copy=True) -> "Problem":
        """The same problem with the parameter vector ``p``, which the parameter check has accepted already.

        A copy of the fields with ``p`` replaced (``dataclasses.replace`` without its ``__init__``, a fifth of
        a batch's preparation: a Problem has no ``__post_init__`` to run). ``copy=False``: ``p`` is a read-only
        float64 vector whose memory nothing writes (a row of a batch's checked table), taken as it is."""
        if not copy and not _read_only_float_vector(p):
            raise ValueError("with_vector(copy=False) takes a read-only, C-contiguous float64 vector whose memory "
                             "no writable array shares")
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.__dict__["p"] = _frozen(p) if copy else p
        if self.road_given is not None:          # the road's rear tyres follow this vector's a + b
            road, ia, ib = self.road_given
            if float(new.p[ia] + new.p[ib]) != self.road.wheelbase:
                road = on_wheelbase(road, self.model.parameter_names, new.p)
                new.__dict__["road"] = road
                new.__dict__["road_params"] = _frozen(np.ascontiguousarray(road.c_parameters()[1], dtype=np.float64))
        return new

    def with_options(self, **changes) -> "Problem":
        """The same problem with some validated options changed (the batch path uses it)."""
        from dataclasses import replace
        return replace(self, options={**self.options, **changes})


@lru_cache(maxsize=64)
def _output_positions(names: tuple) -> dict:
    """``{output name: its index}`` (the first, as ``tuple.index`` gives)."""
    where = {}
    for i, n in enumerate(names):
        where.setdefault(n, i)
    return where


def _read_only_float_vector(p) -> bool:
    """Whether ``p`` is a C-contiguous float64 vector that neither it nor any array it views can write."""
    if not isinstance(p, np.ndarray) or p.ndim != 1 or p.dtype != np.float64 or not p.flags.c_contiguous:
        return False
    a = p
    while isinstance(a, np.ndarray):
        if a.flags.writeable:
            return False
        a = a.base
    return a is None                    # the chain ends in an array that owns its memory


def _frozen(arr) -> np.ndarray:
    arr = np.array(arr, dtype=np.float64, order="C")
    arr.setflags(write=False)
    return arr


def check_rise(rise_time: float, dt: float) -> None:
    """Refuse a road step that rises in less than one integration step: the integrator could not resolve it.

    An ideal step (``rise = 0``) is a jump, which is allowed.
    """
    if 0 < rise_time < dt:
        raise ParameterError(f"the step rises in {rise_time:.3g} s, less than the step dt = {dt:g} s resolves; "
                             f"use rise=0 (an ideal step) or a smaller dt")


def _disturbance(model, road, method, dt):
    """``(road, kind, params)`` checked against the model and what the method can run."""
    given = road is not None                      # (the zero road made here for None suits every model)
    if road is None:
        if not method.runs_in_python(model) or any(i >= 0 for i in model.road_states):
            # the C loops read a disturbance: none is a sampled signal that stays at zero (road heights for a
            # model that integrates its road, the inputs themselves for any other)
            if not any(i >= 0 for i in model.road_states):
                road = SampledInput(t=[0.0, 1.0], values=np.zeros((model.n_w, 2)))
            elif model.n_w > 4:
                raise ParameterError(f"`road` is None but model {model.name!r} has {model.n_w} road inputs "
                                     f"and the generated loops read roads of at most 4 tyres")
            else:
                road = SampledRoad(t=[0.0, 1.0], heights_table=np.zeros((4, 2)))
        else:
            return None, None, _frozen(np.zeros(0))
    if isinstance(road, SampledInput):
        _check_inputs(model, road)
        params = np.concatenate([[road.t.size], road.t, road.values.ravel()])
        return road, ROAD_KINDS["input"], _frozen(np.ascontiguousarray(params, dtype=np.float64))
    if hasattr(road, "c_parameters") and hasattr(road, "heights"):
        if model.n_w > 4:
            raise ParameterError(f"model {model.name!r} has {model.n_w} disturbance inputs; a road gives 4")
        if given:
            _check_road_states(model, road)
        kind, params = road.c_parameters()
        params = np.ascontiguousarray(params, dtype=np.float64)
        if not np.all(np.isfinite(params)):
            raise ParameterError("the road's parameters must all be finite")
        if kind in (ROAD_KINDS["bump"], ROAD_KINDS["step"]):
            if params.shape != (6,):
                raise ShapeError(f"`road` parameters: expected shape (6,) but found {params.shape}")
            if kind == ROAD_KINDS["step"]:
                check_rise(params[1], dt)
            if kind == ROAD_KINDS["bump"] and params[1] <= 0:
                raise ParameterError("the bump's duration must be positive")
            if kind == ROAD_KINDS["bump"] and params[1] < 2 * dt:
                raise ParameterError(f"the bump lasts {params[1]:.3g} s under each tyre, less than two steps "
                                     f"dt = {dt:g} s: the integrator would step over it; use a smaller dt")
        elif kind == ROAD_KINDS["sampled"]:
            n = int(params[0]) if params.size else 0
            if n < 2 or params[0] != n or params.shape != (1 + 5 * n,):
                raise ShapeError(f"sampled road parameters: expected n >= 2 samples and shape (1 + 5 n,), "
                                 f"found {params.shape}")
            times = params[1:1 + n]
            if np.any(np.diff(times) <= 0):
                i = int(np.argmax(np.diff(times) <= 0))
                raise ParameterError(f"sampled road times must be strictly increasing "
                                     f"(t[{i}] = {times[i]} >= t[{i + 1}] = {times[i + 1]})")
        else:
            raise ParameterError(f"unknown road kind {kind!r}")
        return road, int(kind), _frozen(params)
    if hasattr(road, "inputs") and hasattr(road, "n_inputs"):
        _check_inputs(model, road)
        if not method.runs_in_python(model):
            raise ParameterError(f"method {method.name!r} runs in the generated C, which reads roads only; "
                                 f"a {type(road).__name__} needs backend='numpy' or an implicit method")
        return road, None, _frozen(np.zeros(0))
    raise ParameterError(f"`road` must be a road (SlantedBump, Step, SampledRoad), a SampledInput, a "
                         f"FunctionInput or None (got {type(road).__name__})")


def _check_road_states(model, road):
    """Refuse a road (heights under the tyres) for a model whose road inputs are not the rates of road-height states.

    A road gives road input ``i`` the rate of the height under tyre ``i`` (lf, lr, rf, rr) and sets the state
    whose derivative is that input (``z_a' = zd_lf``) to the height itself. A model without such a state reads the
    rate as whatever its input means, a height most often (a 5 cm bump then lifted a quarter car by 27 cm, and an
    ideal step, whose rate is zero but at one instant, moved nothing): refused, with the ways that are right.
    """
    names = model.road_input_names
    if not names:
        raise ParameterError(f"model {model.name!r} has no road inputs: a {type(road).__name__} would move nothing; "
                             f"use road=None")
    states = tuple(model.road_states)
    missing = [names[i] for i in range(len(names)) if i >= len(states) or states[i] < 0]
    if missing:
        n = len(names)
        raise ParameterError(
            f"model {model.name!r}: its road input(s) {', '.join(map(repr, missing))} are not the rate of a road-height "
            f"state (a state whose derivative is the input, as z_a' = zd_lf), and a {type(road).__name__} gives road "
            f"inputs the rates of the heights under the tyres (lf, lr, rf, rr), not the heights: give the model a "
            f"road-height state and read it (a LinearSystem declares its own: road_states=...), or give the inputs "
            f"as they are, SampledInput(t, road.heights(t)[:{n}]) for heights or SampledInput(t, road.rates(t)[:{n}]) "
            f"for rates")


def _check_inputs(model, road):
    """Refuse disturbance inputs given directly (a SampledInput, a FunctionInput) that do not fit ``model``."""
    if road.n_inputs != model.n_w:
        raise ShapeError(f"`road` gives {road.n_inputs} disturbance inputs; model {model.name!r} has "
                         f"{model.n_w} ({', '.join(model.road_input_names) or 'none'})")
    if any(i >= 0 for i in model.road_states):
        raise ParameterError(f"model {model.name!r} integrates its disturbance inputs into road states; "
                             f"give the road heights themselves (a SampledRoad)")


def _controller(model, controller):
    if controller is None:
        shapes = ((0, model.n_x), (model.n_u, 0), (0, 0), (0, 0), (model.n_u, 0))
        return (None, *(_frozen(np.zeros(s)) for s in shapes), ())
    if not isinstance(controller, LinearController):
        raise ParameterError(f"`controller` must be a LinearController (got {type(controller).__name__})")
    c = controller
    check_shape("controller.M", c.M, (c.n_measurements, model.n_x))
    check_shape("controller.Dc", c.Dc, (model.n_u, c.n_measurements))
    if c.n_states > MAX_CONTROLLER or c.n_measurements > MAX_CONTROLLER:
        raise ShapeError(f"controllers are limited to {MAX_CONTROLLER} states and measurements")
    clash = sorted(set(c.state_names) & set(model.state_names))
    if clash:
        raise ParameterError(f"controller state names {clash} clash with the states of {model.name!r}")
    check_shape("controller.Ac", c.Ac, (c.n_states, c.n_states))
    check_shape("controller.Bc", c.Bc, (c.n_states, c.n_measurements))
    check_shape("controller.Cc", c.Cc, (model.n_u, c.n_states))
    return (c, *(_frozen(getattr(c, k)) for k in ("M", "Dc", "Ac", "Bc", "Cc")), tuple(c.state_names))


def initial_state(name: str, value, names):
    """An initial state as given: an array as it is, or a mapping ``{state name: value}`` as a vector in the order
    of ``names``, the states it does not name at zero (``x0={"z": 0.02}``).

    Raises
    ------
    ParameterError
        For a name that is not one of ``names``, or a value that is not a finite number.
    """
    if not isinstance(value, Mapping):
        return value
    names = tuple(names)
    for key in value:
        if key not in names:
            whose = f"its states: {', '.join(names)}" if names else "there are none"
            raise ParameterError(f"`{name}` sets {key!r}, which is not a state ({whose})")
    return np.array([finite_float(f"{name}[{n!r}]", value[n]) if n in value else 0.0 for n in names])


def _n_steps(t_end, dt):
    ratio = t_end / dt
    if not math.isfinite(ratio):
        raise ParameterError(f"`t_end` / `dt` = {ratio!r} steps: give a larger `dt`")
    n = int(round(ratio)) if abs(ratio - round(ratio)) <= 1e-9 * ratio else int(math.ceil(ratio))
    return max(n, 1)


def prepare(model, method, road, t_end, *, dt=None, controller=None, params=None, x0=None, xc0=None,
            outputs=None, options=None) -> Problem:
    """Validate everything :func:`~modelgen.simulation.simulate` takes, once, for ``method`` on backend ``model``.

    Raises
    ------
    ParameterError, ShapeError
        For anything that is not acceptable, naming the argument; nothing runs.
    """
    opts = method.check_options(dict(options or {}))
    t_end = finite_float("t_end", t_end, positive=True)
    if dt is None:
        if method.needs_dt:
            raise ParameterError(f"method {method.name!r} needs `dt`: {method.dt_meaning}")
        dt_value, n_steps = math.nan, 1
    else:
        dt_value = finite_float("dt", dt, positive=True)
        n_steps = _n_steps(t_end, dt_value)
    if opts.get("h_min") is not None and dt is not None and opts["h_min"] >= min(dt_value, t_end):
        raise ParameterError(f"`h_min` = {opts['h_min']:g} s is not below the output interval (dt = {dt_value:g} s, "
                             f"t_end = {t_end:g} s), which bounds every step: give a smaller one")
    if method.fixed_steps and n_steps > opts["max_steps"]:
        raise ParameterError(f"`t_end` / `dt` = {n_steps} steps is more than `max_steps` = {opts['max_steps']}; "
                             f"raise `max_steps` or `dt`")
    p = _frozen(model.parameter_vector(params))
    given, road = road, on_wheelbase(road, model.parameter_names, p)
    follows = road is not given                 # its rear tyres at the model's a + b, run by run
    road, kind, road_params = _disturbance(model, road, method,
                                           dt_value if dt is not None and method.dt_is_step else 0.0)
    c, M, Dc, Ac, Bc, Cc, cnames = _controller(model, controller)
    method.check_controller(c)
    # the road heights x0 gives a value of its own: those a mapping names, and an array's that are not 0 (an array has
    # a slot for every state: a zero there is its placeholder)
    named = set() if x0 is None else set(x0) if isinstance(x0, Mapping) else None
    x0 = np.zeros(model.n_x) if x0 is None else finite_array("x0", initial_state("x0", x0, model.state_names),
                                                               (model.n_x,))
    heights = []
    if named != set() and any(i >= 0 for i in model.road_states):      # (nothing to look at without an x0)
        at_rest = (np.asarray(road.heights(0.0), dtype=float).reshape(-1)[:model.n_w] if hasattr(road, "heights")
                   else np.zeros(model.n_w))
        heights = [model.state_names[i] for k, i in enumerate(model.road_states) if i >= 0 and x0[i] != at_rest[k]
                   and (model.state_names[i] in named if named is not None else x0[i] != 0)]
    if heights:         # the road sets them at every step, the first included: a value of its own would be lost
        raise ParameterError(
            f"`x0` sets {', '.join(map(repr, heights))} of {model.name!r}, a road-height state (its derivative is "
            f"exactly a disturbance input), otherwise than the road: the road sets it to the height under its tyre, "
            f"at t = 0 too (0 without a road), so its initial value would be discarded. Start the road where you want "
            f"it (a SampledRoad), or, for a state that only integrates an input, write its derivative otherwise than "
            f"the input alone")
    try:
        xc0 = (np.zeros(len(cnames)) if xc0 is None
               else finite_array("xc0", initial_state("xc0", xc0, cnames), (len(cnames),)))
    except ShapeError:
        if cnames:
            raise
        whose = "no controller was given" if controller is None else "this controller has no states (a static gain)"
        raise ShapeError(f"`xc0` is the controller's initial state, but {whose}: leave it out "
                         f"(got {np.size(xc0)} values)") from None
    if outputs is None:
        names = model.output_names
    else:
        if isinstance(outputs, str):
            raise ParameterError("`outputs` must be a sequence of output names, not one string")
        try:
            names = tuple(outputs)
        except TypeError:
            raise ParameterError(f"`outputs` must be a sequence of output names (got {type(outputs).__name__})") from None
        odd = [n for n in names if not isinstance(n, str)]
        if odd:
            raise ParameterError(f"`outputs` must be output names (str); got {odd[0]!r} ({type(odd[0]).__name__})")
        unknown = [n for n in names if n not in model.output_names and not method.output_known(model, n)]
        if unknown:
            raise ParameterError(f"unknown outputs {unknown} of model {model.name!r} "
                                 f"(known: {', '.join(model.output_names)})")
    where = _output_positions(model.output_names)
    index = np.array([where.get(n, -1) for n in names], dtype=np.int64)
    index.setflags(write=False)
    y0 = np.concatenate([x0, xc0])
    if "blowup" in opts and opts["blowup"] is None:
        opts["blowup"] = 1e6 * max(1.0, float(np.max(np.abs(y0), initial=0.0)))
    problem = Problem(model=model, method=method, road=road, road_kind=kind, road_params=road_params, controller=c,
                      M=M, Dc=Dc, Ac=Ac, Bc=Bc, Cc=Cc, controller_states=cnames, p=p,
                      y0=_frozen(y0), t_end=t_end, dt=dt_value, n_steps=n_steps,
                      out_names=names, out_index=index, options=opts,
                      road_given=(given, model.parameter_names.index("a"), model.parameter_names.index("b"))
                      if follows else None)
    row = 8 * (1 + problem.y0.size + model.n_u + index.size)
    # a method without fixed steps that is given `dt` records at its multiples: the same estimate holds
    if (method.fixed_steps or dt is not None) and problem.record_bytes > MAX_RECORD_BYTES:
        raise ParameterError(f"recording {problem.n_records} rows of {row} bytes is more than "
                             f"{MAX_RECORD_BYTES / 1024 ** 3:g} GiB; raise `record_every` or record fewer `outputs`")
    return problem
