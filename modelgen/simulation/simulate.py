"""Whole simulations of a generated model: the compiled C loop, its pure-numpy reference, and batches on all cores."""

from __future__ import annotations

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..linear.controllers import LinearController
from ..codegen.constants import MAX_CONTROLLER, METHOD_CODES
from ..errors import ParameterError, ShapeError, SimulationError
from ..symbolic.model import check_shape
from ..parameters import ParameterSet
from ..results import SimulationResult
from .roads import KIND_BUMP, KIND_SAMPLED, KIND_STEP

__all__ = [
    "METHODS",
    "CompiledModel",
    "NumpyModel",
    "load",
    "numpy_model",
    "simulate",
    "simulate_batch",
    "summary",
]

#: Integration methods by name, and the code the generated C knows them by.
METHODS = dict(METHOD_CODES)
_ALIASES = {"km": "kutta-merson", "km-adaptive": "kutta-merson-adaptive"}
_STAGES = {0: 4, 1: 5, 2: 5}
_MAX_CONTROLLER = MAX_CONTROLLER
_MAX_RECORDS = 50_000_000


@dataclass(frozen=True, eq=False)
class _Job:
    """One simulation's input, validated and converted to contiguous arrays (shared by both backends)."""

    p: np.ndarray
    road: object
    road_kind: int
    road_params: np.ndarray
    M: np.ndarray
    Dc: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    controller_states: tuple
    y0: np.ndarray
    method: int
    t_end: float
    dt: float
    n_steps: int
    record_every: int
    rtol: float
    atol: float
    h_min: float
    max_steps: int
    blowup: float
    out_names: tuple
    out_index: np.ndarray

    @property
    def n_records(self) -> int:
        return 1 + -(-self.n_steps // self.record_every)

    def grid(self, k: int) -> float:
        return self.t_end if k >= self.n_steps else k * self.dt


def _finite_float(name, value, positive=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number (got {value!r})") from None
    if not math.isfinite(v):
        raise ParameterError(f"`{name}` must be finite (got {v!r})")
    if positive and v <= 0:
        raise ParameterError(f"`{name}` must be positive (got {v!r})")
    return v


def _finite_array(name, value, shape):
    arr = check_shape(name, value, shape)
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.ravel()))[0])
        raise ParameterError(f"all entries of `{name}` must be finite (entry {bad} is {arr.ravel()[bad]!r})")
    return np.ascontiguousarray(arr, dtype=np.float64)


class _Backend:
    """What both backends share: the symbol orders, input validation and the result layout."""

    backend = "?"

    def __init__(self, meta: dict):
        self.name = meta["name"]
        self.state_names = tuple(meta["states"])
        self.input_names = tuple(meta["inputs"])
        self.road_input_names = tuple(meta["road_inputs"])
        self.road_states = tuple(int(i) for i in meta["road_states"])
        self.parameter_names = tuple(meta["parameters"])
        self.defaults = np.array(meta["defaults"], dtype=float)
        self.output_names = tuple(meta["outputs"])
        self.meta = meta
        if len(self.road_input_names) > 4:
            raise ShapeError(f"model {self.name!r} has {len(self.road_input_names)} road inputs; roads give at most 4")

    n_x = property(lambda self: len(self.state_names))
    n_u = property(lambda self: len(self.input_names))
    n_w = property(lambda self: len(self.road_input_names))
    n_p = property(lambda self: len(self.parameter_names))

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}: {self.n_x} states, {self.n_u} inputs, {self.n_p} parameters)"

    # Validation --------------------------------------------------------------
    def parameter_vector(self, params=None) -> np.ndarray:
        """The parameter vector in this model's order from ``None`` (defaults), a ParameterSet, a dict of changes, or an array."""
        if params is None:
            return self.defaults.copy()
        if isinstance(params, ParameterSet):
            names = tuple(params)
            if set(names) != set(self.parameter_names):
                missing = sorted(set(self.parameter_names) - set(names))
                extra = sorted(set(names) - set(self.parameter_names))
                raise ParameterError(f"`params` is a ParameterSet of {params.catalogue.title!r}, not of model "
                                     f"{self.name!r} (missing {missing}, unknown {extra})")
            return _finite_array("params", [params[n] for n in self.parameter_names], (self.n_p,))
        if isinstance(params, dict):
            unknown = sorted(set(params) - set(self.parameter_names))
            if unknown:
                raise ParameterError(f"unknown parameters {unknown} for model {self.name!r}")
            vec = self.defaults.copy()
            for k, v in params.items():
                vec[self.parameter_names.index(k)] = _finite_float(f"params[{k!r}]", v)
            return vec
        return _finite_array("params", params, (self.n_p,))

    def _road(self, road, dt):
        if not hasattr(road, "c_parameters") or not hasattr(road, "heights"):
            raise ParameterError(f"`road` must be a road of modelgen.simulation.roads (got {type(road).__name__})")
        kind, params = road.c_parameters()
        params = np.ascontiguousarray(params, dtype=np.float64)
        if not np.all(np.isfinite(params)):
            raise ParameterError("the road's parameters must all be finite")
        if kind in (KIND_BUMP, KIND_STEP):
            if params.shape != (6,):
                raise ShapeError(f"`road` parameters: expected shape (6,) but found {params.shape}")
            if kind == KIND_STEP and 0 < params[1] < dt:
                raise ParameterError(f"the step rises in {params[1]:.3g} s, less than the step dt = {dt:g} s "
                                     f"resolves; use rise=0 (an ideal step) or a smaller dt")
            if kind == KIND_BUMP and params[1] <= 0:
                raise ParameterError("the bump's duration must be positive")
        elif kind == KIND_SAMPLED:
            n = int(params[0]) if params.size else 0
            if n < 2 or params[0] != n or params.shape != (1 + 5 * n,):
                raise ShapeError(f"sampled road parameters: expected n >= 2 samples and shape (1 + 5 n,), "
                                 f"found {params.shape}")
            t = params[1:1 + n]
            if np.any(np.diff(t) <= 0):
                i = int(np.argmax(np.diff(t) <= 0))
                raise ParameterError(f"sampled road times must be strictly increasing "
                                     f"(t[{i}] = {t[i]} >= t[{i + 1}] = {t[i + 1]})")
        else:
            raise ParameterError(f"unknown road kind {kind!r}")
        return int(kind), params

    def _controller(self, controller):
        if controller is None:
            z = np.zeros
            return z((0, self.n_x)), z((self.n_u, 0)), z((0, 0)), z((0, 0)), z((self.n_u, 0)), ()
        if not isinstance(controller, LinearController):
            raise ParameterError(f"`controller` must be a LinearController (got {type(controller).__name__})")
        c = controller
        check_shape("controller.M", c.M, (c.n_measurements, self.n_x))
        check_shape("controller.Dc", c.Dc, (self.n_u, c.n_measurements))
        if c.n_states > _MAX_CONTROLLER or c.n_measurements > _MAX_CONTROLLER:
            raise ShapeError(f"controllers are limited to {_MAX_CONTROLLER} states and measurements")
        clash = sorted(set(c.state_names) & set(self.state_names))
        if clash:
            raise ParameterError(f"controller state names {clash} clash with the states of {self.name!r}")
        return c.M, c.Dc, c.Ac, c.Bc, c.Cc, tuple(c.state_names)

    def prepare(self, road, t_end, dt, *, method="rk4", controller=None, params=None, x0=None, xc0=None,
                outputs=None, record_every=1, rtol=1e-6, atol=1e-9, h_min=None, max_steps=10_000_000,
                blowup=1e6) -> _Job:
        """Validate a simulation's input (everything :func:`simulate` takes); nothing runs yet.

        Raises
        ------
        ParameterError, ShapeError
            For anything that is not acceptable, naming the argument.
        """
        t_end = _finite_float("t_end", t_end, positive=True)
        dt = _finite_float("dt", dt, positive=True)
        if not isinstance(method, str) or _ALIASES.get(method, method) not in METHODS:
            raise ParameterError(f"unknown `method` {method!r} (known: {', '.join(list(METHODS) + list(_ALIASES))})")
        code = METHODS[_ALIASES.get(method, method)]
        ratio = t_end / dt
        n_steps = int(round(ratio)) if abs(ratio - round(ratio)) <= 1e-9 * ratio else int(math.ceil(ratio))
        n_steps = max(n_steps, 1)
        if isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer)) or record_every < 1:
            raise ParameterError(f"`record_every` must be a positive integer (got {record_every!r})")
        if 1 + n_steps // int(record_every) > _MAX_RECORDS:
            raise ParameterError(f"{n_steps} steps recorded every {record_every} is more than "
                                 f"{_MAX_RECORDS} rows; raise `record_every`")
        rtol = _finite_float("rtol", rtol, positive=True)
        atol = _finite_float("atol", atol, positive=True)
        h_min = dt * 1e-9 if h_min is None else _finite_float("h_min", h_min, positive=True)
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise ParameterError(f"`max_steps` must be a positive integer (got {max_steps!r})")
        blowup = _finite_float("blowup", blowup, positive=True)
        p = self.parameter_vector(params)
        kind, road_params = self._road(road, dt)
        M, Dc, Ac, Bc, Cc, cnames = self._controller(controller)
        x0 = np.zeros(self.n_x) if x0 is None else _finite_array("x0", x0, (self.n_x,))
        xc0 = np.zeros(len(cnames)) if xc0 is None else _finite_array("xc0", xc0, (len(cnames),))
        if outputs is None:
            names = self.output_names
        else:
            if isinstance(outputs, str):
                raise ParameterError("`outputs` must be a sequence of output names, not one string")
            names = tuple(outputs)
            unknown = [n for n in names if n not in self.output_names]
            if unknown:
                raise ParameterError(f"unknown outputs {unknown} of model {self.name!r} "
                                     f"(known: {', '.join(self.output_names)})")
        index = np.array([self.output_names.index(n) for n in names], dtype=np.int64)
        return _Job(p=p, road=road, road_kind=kind, road_params=road_params, M=M, Dc=Dc, Ac=Ac, Bc=Bc, Cc=Cc,
                    controller_states=cnames, y0=np.concatenate([x0, xc0]), method=code, t_end=t_end, dt=dt,
                    n_steps=n_steps, record_every=int(record_every), rtol=rtol, atol=atol, h_min=h_min,
                    max_steps=int(max_steps), blowup=blowup, out_names=names, out_index=index)

    def simulate(self, road, t_end, dt, **options) -> SimulationResult:
        """Simulate the model over ``road`` for ``t_end`` seconds; see :func:`simulate`."""
        return self.run(self.prepare(road, t_end, dt, **options))

    # Results -------------------------------------------------------------------
    def _result(self, job, t, y, u, out, status) -> SimulationResult:
        names = self.state_names + job.controller_states
        states = {n: y[:, i] for i, n in enumerate(names)}
        outputs = {n: out[:, i] for i, n in enumerate(job.out_names)}
        for i, n in enumerate(self.input_names):
            outputs.setdefault(n, u[:, i])
        info = {"backend": self.backend, "model": self.name,
                "method": [k for k, v in METHODS.items() if v == job.method][0], "dt": job.dt,
                "t_end": job.t_end, **status}
        return SimulationResult(t=t, states=states, outputs=outputs, info=info)

    def _failure(self, job, code, t, index, value):
        names = self.state_names + job.controller_states
        what = names[index] if 0 <= index < len(names) else "?"
        if code == 2:
            raise SimulationError(f"{self.name}: the simulation blew up at t = {t:.6g} s: state {what!r} = "
                                  f"{value!r} (limit +-{job.blowup:g}); an unstable controller, or a step too "
                                  f"large for the fastest dynamics?")
        if code == 3:
            raise SimulationError(f"{self.name}: the adaptive step fell below h_min = {job.h_min:g} s at "
                                  f"t = {t:.6g} s (state {what!r} = {value!r})")
        if code == 4:
            raise SimulationError(f"{self.name}: more than max_steps = {job.max_steps} steps before t = {t:.6g} s")
        if code == 5:
            raise MemoryError(f"{self.name}: the simulator could not allocate its work arrays")
        raise SimulationError(f"{self.name}: the C simulator refused its input (status {code}); "
                              f"this is a bug of the wrapper, which should have refused it first")


# The compiled backend ----------------------------------------------------------

class CompiledModel(_Backend):
    """A model compiled from its generated C (see :func:`load`): right-hand side, Jacobian, outputs and the loop."""

    backend = "c"

    def __init__(self, extension):
        super().__init__(extension.meta)
        self.extension = extension
        self._ffi = extension.ffi
        self._lib = extension.lib
        self._f = {k: getattr(self._lib, f"{self.name}_{k}")
                   for k in ("rhs", "jacobian", "outputs", "simulate", "system_rhs", "road")}

    def _ptr(self, arr, kind="double"):
        return self._ffi.from_buffer(f"{kind}[]", arr, require_writable=False)

    def _point(self, t, x, u, w, p):
        t = _finite_float("t", t)
        x = _finite_array("x", x, (self.n_x,))
        u = _finite_array("u", np.zeros(self.n_u) if u is None else u, (self.n_u,))
        w = _finite_array("w", np.zeros(self.n_w) if w is None else w, (self.n_w,))
        p = self.parameter_vector(p)
        return t, x, _nonempty(u), _nonempty(w), p

    def rhs(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        """``f(t, x, u, w, p)`` from the generated C."""
        t, x, u, w, p = self._point(t, x, u, w, params)
        dx = np.empty(self.n_x)
        self._f["rhs"](t, self._ptr(x), self._ptr(u), self._ptr(w), self._ptr(p), self._ffi.from_buffer("double[]", dx))
        return dx

    def jacobian(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        """``df/dx`` (n_x, n_x) from the generated analytic Jacobian."""
        t, x, u, w, p = self._point(t, x, u, w, params)
        jac = np.empty((self.n_x, self.n_x))
        self._f["jacobian"](t, self._ptr(x), self._ptr(u), self._ptr(w), self._ptr(p),
                            self._ffi.from_buffer("double[]", jac))
        return jac

    def outputs(self, t, x, u=None, w=None, params=None) -> dict:
        """The named outputs at one point."""
        t, x, u, w, p = self._point(t, x, u, w, params)
        out = np.empty(max(len(self.output_names), 1))
        self._f["outputs"](t, self._ptr(x), self._ptr(u), self._ptr(w), self._ptr(p),
                           self._ffi.from_buffer("double[]", out))
        return dict(zip(self.output_names, out))

    def _system(self, job, keep):
        ffi = self._ffi
        sys_ = ffi.new(f"{self.name}_system *")
        arrays = {k: _nonempty(np.ascontiguousarray(getattr(job, k), dtype=np.float64))
                  for k in ("p", "road_params", "M", "Dc", "Ac", "Bc", "Cc")}
        keep.append(arrays)
        sys_.p = self._ptr(arrays["p"])
        sys_.road_kind = job.road_kind
        sys_.n_road = job.road_params.size
        sys_.road = self._ptr(arrays["road_params"])
        sys_.ny = job.M.shape[0]
        sys_.nc = job.Ac.shape[0]
        for k in ("M", "Dc", "Ac", "Bc", "Cc"):
            setattr(sys_, k, self._ptr(arrays[k]))
        return sys_

    def closed_loop(self, road, *, controller=None, params=None):
        """The compiled closed-loop right-hand side ``dy = g(t, y)`` (one C call per evaluation) and ``y0``.

        For comparisons of a Python-driven integrator with the C loop; a
        simulation should use :meth:`simulate`, which calls C once.
        """
        job = self.prepare(road, 1.0, 1.0, controller=controller, params=params, outputs=())
        keep = []
        sys_ = self._system(job, keep)
        n = job.y0.size
        f, ffi = self._f["system_rhs"], self._ffi

        def g(t, y):
            y = np.ascontiguousarray(y, dtype=np.float64)
            if y.shape != (n,):
                raise ShapeError(f"`y`: expected shape ({n},) but found {y.shape}")
            dy = np.empty(n)
            f(sys_, float(t), ffi.from_buffer("double[]", y), ffi.from_buffer("double[]", dy))
            return dy

        g._keep = (keep, sys_)
        return g, job.y0.copy()

    def run(self, job: _Job) -> SimulationResult:
        """Run a prepared simulation in C: one call, the GIL released while it runs."""
        ffi = self._ffi
        keep = []
        sys_ = self._system(job, keep)
        opt = ffi.new(f"{self.name}_options *")
        opt.method, opt.t_end, opt.dt, opt.n_steps = job.method, job.t_end, job.dt, job.n_steps
        opt.record_every, opt.rtol, opt.atol, opt.h_min = job.record_every, job.rtol, job.atol, job.h_min
        opt.max_steps, opt.blowup = job.max_steps, job.blowup
        n, n_rec, n_out = job.y0.size, job.n_records, job.out_index.size
        t = np.empty(n_rec)
        y = np.empty((n_rec, n))
        u = np.empty((n_rec, self.n_u))
        out = np.empty((n_rec, n_out))
        index = _nonempty(job.out_index)
        rec = ffi.new(f"{self.name}_record *")
        rec.n_rec = n_rec
        bufs = [_nonempty(a) for a in (t, y, u, out)]
        keep.append(bufs)
        rec.t, rec.y, rec.u, rec.out = (ffi.from_buffer("double[]", b) for b in bufs)
        rec.n_out = n_out
        rec.out_index = ffi.from_buffer("int64_t[]", index)
        st = ffi.new(f"{self.name}_status *")
        y0 = _nonempty(job.y0)
        code = self._f["simulate"](sys_, opt, self._ptr(y0), rec, st)
        if code != 0:
            self._failure(job, code, st.bad_time, st.bad_index, st.bad_value)
        k = st.n_recorded
        status = {"steps": st.steps, "rejected": st.rejected, "rhs_evals": st.rhs_evals}
        return self._result(job, t[:k], y[:k], u[:k], out[:k] if n_out else np.empty((k, 0)), status)


def _nonempty(a):
    """C needs a valid pointer even for an empty array."""
    return a if a.size else np.zeros(1, dtype=a.dtype)


def load(name: str = "vehicle7dof", *, verbose=True, **build_options) -> CompiledModel:
    """The compiled model ``name``: built from ``generated/<name>`` on first use (saying so), cached after.

    Raises
    ------
    BuildError
        If there is no C compiler (the message says how to install one; the
        numpy backend, :func:`numpy_model`, still works) or it fails.
    """
    from ..codegen.build import load_extension
    return CompiledModel(load_extension(name, verbose=verbose, **build_options))


# The numpy reference backend -------------------------------------------------

class NumpyModel(_Backend):
    """The reference backend: the sympy model through ``lambdify`` and the same integrators in numpy.

    Slow (one Python call per stage) but independent of the generated C; it
    reads the road through the road objects' own ``heights``/``rates``.
    """

    backend = "numpy"

    def __init__(self, model):
        from ..codegen.render import road_state_indices
        meta = {"name": model.name, "states": model.state_names, "inputs": model.input_names,
                "road_inputs": model.road_input_names, "road_states": road_state_indices(model),
                "parameters": [str(s) for s in model.parameters],
                "defaults": [model.catalogue[str(s)].value for s in model.parameters],
                "outputs": list(model.outputs)}
        super().__init__(meta)
        self.model = model

    @cached_property
    def _functions(self):
        import sympy as sp
        from ..codegen.render import state_jacobian
        from ..symbolic.model import TIME
        m = self.model
        args = [TIME, list(m.states), list(m.inputs), list(m.road_inputs), list(m.parameters)]
        return (sp.lambdify(args, list(m.rhs), modules="numpy", cse=True),
                sp.lambdify(args, state_jacobian(m), modules="numpy", cse=True),
                sp.lambdify(args, list(m.outputs.values()), modules="numpy", cse=True))

    def rhs(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        u = np.zeros(self.n_u) if u is None else u
        w = np.zeros(self.n_w) if w is None else w
        return np.array(self._functions[0](float(t), x, u, w, self.parameter_vector(params)), dtype=float)

    def jacobian(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        u = np.zeros(self.n_u) if u is None else u
        w = np.zeros(self.n_w) if w is None else w
        return np.array(self._functions[1](float(t), x, u, w, self.parameter_vector(params)), dtype=float)

    def outputs(self, t, x, u=None, w=None, params=None) -> dict:
        u = np.zeros(self.n_u) if u is None else u
        w = np.zeros(self.n_w) if w is None else w
        vals = self._functions[2](float(t), x, u, w, self.parameter_vector(params))
        return dict(zip(self.output_names, np.array(vals, dtype=float)))

    def _pieces(self, job):
        nx, road = self.n_x, job.road
        nw = self.n_w
        pairs = [(j, i) for j, i in enumerate(self.road_states) if i >= 0]
        rhs = self._functions[0]

        def state(t, y):
            x = y[:nx].copy()
            h = np.asarray(road.heights(t), dtype=float)[:nw]
            r = np.asarray(road.rates(t), dtype=float)[:nw]
            for j, i in pairs:
                x[i] = h[j]
            return x, r

        def control(x, xc):
            ym = job.M @ x
            return -(job.Cc @ xc + job.Dc @ ym), job.Ac @ xc + job.Bc @ ym

        def g(t, y):
            x, r = state(t, y)
            u, dxc = control(x, y[nx:])
            dx = np.array(rhs(t, x, u, r, job.p), dtype=float)
            for _, i in pairs:
                dx[i] = 0.0
            return np.concatenate([dx, dxc])

        def set_road(t, y):
            h = np.asarray(road.heights(t), dtype=float)[:nw]
            for j, i in pairs:
                y[i] = h[j]

        return state, control, g, set_road, [i for _, i in pairs]

    def closed_loop(self, road, *, controller=None, params=None):
        """The closed-loop right-hand side ``dy = g(t, y)`` in numpy, and ``y0``."""
        job = self.prepare(road, 1.0, 1.0, controller=controller, params=params, outputs=())
        return self._pieces(job)[2], job.y0.copy()

    def run(self, job: _Job) -> SimulationResult:
        """Run a prepared simulation step by step in numpy: the same arithmetic as the C loop."""
        state, control, g, set_road, road_idx = self._pieces(job)
        out_fn = self._functions[2]
        n, nx = job.y0.size, self.n_x
        mask = np.ones(n, dtype=bool)
        mask[road_idx] = False
        rows_t, rows_y, rows_u, rows_out = [], [], [], []
        counts = {"steps": 0, "rejected": 0, "rhs_evals": 0}

        def record(t, y):
            x, r = state(t, y)
            u, _ = control(x, y[nx:])
            rows_t.append(t)
            rows_y.append(y.copy())
            rows_u.append(u)
            if job.out_index.size:
                rows_out.append(np.array(out_fn(t, x, u, r, job.p), dtype=float)[job.out_index])

        def rk4(t, h, y):
            h2, h6 = h / 2.0, h / 6.0
            k1 = g(t, y)
            k2 = g(t + h2, y + h2 * k1)
            k3 = g(t + h2, y + h2 * k2)
            k4 = g(t + h, y + h * k3)
            return y + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

        def km(t, h, y):
            h3, h6, h8, h2, h30 = h / 3.0, h / 6.0, h / 8.0, h / 2.0, h / 30.0
            k1 = g(t, y)
            k2 = g(t + h3, y + h3 * k1)
            k3 = g(t + h3, y + h6 * (k1 + k2))
            k4 = g(t + h2, y + h8 * (k1 + 3.0 * k3))
            k5 = g(t + h, y + h2 * (k1 - 3.0 * k3 + 4.0 * k4))
            return y + h6 * (k1 + 4.0 * k4 + k5), h30 * (2.0 * k1 - 9.0 * k3 + 8.0 * k4 - k5)

        def bad(t, y):
            ok = np.abs(y) <= job.blowup
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                self._failure(job, 2, t, i, float(y[i]))

        y = job.y0.copy()
        set_road(0.0, y)
        record(0.0, y)
        h = job.dt
        for step in range(job.n_steps):
            t0, t1 = job.grid(step), job.grid(step + 1)
            if job.method in (0, 1):
                y = rk4(t0, t1 - t0, y) if job.method == 0 else km(t0, t1 - t0, y)[0]
                counts["rhs_evals"] += _STAGES[job.method]
                set_road(t1, y)
                counts["steps"] += 1
                bad(t1, y)
            else:
                t = t0
                while t < t1:
                    hs, last = h, False
                    if t + 1.01 * hs >= t1:
                        hs, last = t1 - t, True
                    ynew, err = km(t, hs, y)
                    counts["rhs_evals"] += 5
                    scale = job.atol + job.rtol * np.maximum(np.abs(y), np.abs(ynew))
                    e = (np.abs(err) / scale)[mask]
                    norm = float(np.max(e)) if e.size else 0.0
                    if np.isnan(e).any():
                        norm = math.nan
                    if norm <= 1.0:
                        fac = 4.0 if norm == 0.0 else min(4.0, max(0.2, 0.9 * norm ** -0.2))
                        t = t1 if last else t + hs
                        y = ynew
                        set_road(t, y)
                        counts["steps"] += 1
                        bad(t, y)
                        if not (last and hs < h and fac >= 1.0):
                            h = hs * fac
                    else:
                        counts["rejected"] += 1
                        h = hs * (max(0.2, 0.9 * norm ** -0.2) if norm == norm else 0.2)
                        if h < job.h_min:
                            bad_i = np.flatnonzero(~(np.abs(err) <= scale) & mask)
                            i = int(bad_i[0]) if bad_i.size else -1
                            self._failure(job, 3, t, i, float(ynew[i]) if i >= 0 else math.nan)
                    if counts["steps"] + counts["rejected"] >= job.max_steps:
                        self._failure(job, 4, t, -1, math.nan)
            if (step + 1) % job.record_every == 0 or step + 1 == job.n_steps:
                record(t1, y)
        k = len(rows_t)
        out = np.array(rows_out) if job.out_index.size else np.empty((k, 0))
        return self._result(job, np.array(rows_t), np.array(rows_y), np.array(rows_u).reshape(k, self.n_u),
                            out, counts)


def numpy_model(model) -> NumpyModel:
    """The numpy reference backend of ``model`` (a :class:`~modelgen.symbolic.model.Model` or a registered name)."""
    if isinstance(model, str):
        from ..symbolic.registry import model_factory
        model = model_factory(model)()
    return NumpyModel(model)


# The functions most callers use ------------------------------------------------

def _backend(model, backend):
    from ..symbolic.model import Model
    if backend not in (None, "c", "numpy"):
        raise ParameterError(f"unknown `backend` {backend!r} (known: 'c', 'numpy')")
    if isinstance(model, _Backend):
        if backend is not None and backend != model.backend:
            return load(model.name) if backend == "c" else numpy_model(model.name)
        return model
    if isinstance(model, str):
        return numpy_model(model) if backend == "numpy" else load(model)
    if isinstance(model, Model):
        return NumpyModel(model) if backend == "numpy" else load(model.name)
    raise ParameterError(f"`model` must be a model name, a Model or a loaded model (got {type(model).__name__})")


def simulate(model, road, t_end, dt, *, backend=None, method="rk4", controller=None, params=None, x0=None,
             xc0=None, outputs=None, record_every=1, rtol=1e-6, atol=1e-9, h_min=None, max_steps=10_000_000,
             blowup=1e6) -> SimulationResult:
    """Simulate a model over a road, the whole run in compiled C (or in numpy, the reference).

    Parameters
    ----------
    model : str, Model, CompiledModel or NumpyModel
        A registered model name (``"vehicle7dof"``), a sympy model, or a loaded backend.
    road : SlantedBump, Step or SampledRoad
        Evaluated at every stage; the road-height states are set to it, not integrated.
    t_end : float
        End time, s (> 0).
    dt : float
        The fixed step, or for ``"kutta-merson-adaptive"`` the output interval
        (the adaptive steps land on every multiple of it), s (> 0).
    backend : {None, "c", "numpy"}
        ``None``: what ``model`` is (a name or a Model means compiled C).
    method : {"rk4", "kutta-merson", "kutta-merson-adaptive"}
        Classical RK4; the Kutta-Merson scheme the thesis used (section 4.2,
        0.002 s); or Kutta-Merson with step control by its error estimate
        (``rtol``, ``atol``). A switching damper is discontinuous: use a fixed
        step, with which the switching law is evaluated at every stage.
    controller : LinearController, optional
        ``y = M x, xc' = Ac xc + Bc y, u = -(Cc xc + Dc y)``, run inside the
        loop; none means ``u = 0`` (a passive vehicle).
    params : ParameterSet, dict of changes, or array (n_p,), optional
    x0, xc0 : array, optional
        Initial model and controller states (zeros; road heights are set from the road).
    outputs : sequence of str, optional
        Which model outputs to record (all by default; ``()`` for none). The
        control inputs are always recorded, under their names.
    record_every : int
        Record every so many steps (and the last).
    blowup : float
        A state beyond ``+-blowup`` or not finite stops the run with an error.

    Returns
    -------
    SimulationResult
        ``states`` (model then controller states), ``outputs``, and ``info``
        (backend, method, steps, rejected steps, right-hand-side evaluations).

    Raises
    ------
    ParameterError, ShapeError
        For unacceptable input, before anything runs.
    SimulationError
        When the simulation blows up, naming the time and the state.
    """
    b = _backend(model, backend)
    return b.simulate(road, t_end, dt, method=method, controller=controller, params=params, x0=x0, xc0=xc0,
                      outputs=outputs, record_every=record_every, rtol=rtol, atol=atol, h_min=h_min,
                      max_steps=max_steps, blowup=blowup)


def _broadcast(name, value, n, single):
    if single(value):
        return [value] * n
    seq = list(value)
    if len(seq) == 1:
        return seq * n
    if len(seq) != n:
        raise ShapeError(f"`{name}` has {len(seq)} entries for a batch of {n}")
    return seq


def simulate_batch(model, roads, t_end, dt, *, params=None, controllers=None, reduce=None, workers=None,
                   backend=None, **options) -> list:
    """Many simulations in one call, spread over the cores: one per parameter set, controller or road.

    Parameters
    ----------
    model, t_end, dt, backend, **options
        As for :func:`simulate` (the same options for every run).
    roads : road or sequence of roads
    params : None, ParameterSet, dict, array (n_p,) or (N, n_p), or sequence of these
    controllers : None, LinearController, or sequence of them
        Lists of length 1 and single values are used for every run; the
        other lists must all have the batch's length N.
    reduce : callable, optional
        ``reduce(result) -> anything``, applied in the worker as each run
        ends (so only what it returns is kept); :func:`summary` makes one.
        Without it the full :class:`SimulationResult` of every run is returned.
    workers : int, optional
        Threads (default: the number of CPUs). The compiled loop releases
        the GIL, so the threads run on all cores; the numpy backend runs
        them one after another.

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
    b = _backend(model, backend)
    is_params = lambda v: (v is None or isinstance(v, (ParameterSet, dict))
                           or (isinstance(v, np.ndarray) and v.ndim == 1))
    if isinstance(params, np.ndarray) and params.ndim == 2:
        params = list(params)
    is_road = lambda v: hasattr(v, "c_parameters")
    is_ctrl = lambda v: v is None or isinstance(v, LinearController)
    sizes = [len(v) for v, single in ((params, is_params), (controllers, is_ctrl), (roads, is_road))
             if not single(v)]
    n = max(sizes) if sizes else 1
    ps = _broadcast("params", params, n, is_params)
    cs = _broadcast("controllers", controllers, n, is_ctrl)
    rs = _broadcast("roads", roads, n, is_road)
    jobs = [b.prepare(r, t_end, dt, params=p, controller=c, **options) for p, c, r in zip(ps, cs, rs)]

    def one(i):
        try:
            res = b.run(jobs[i])
        except SimulationError as exc:
            raise SimulationError(f"run {i} of the batch: {exc}") from None
        return reduce(res) if reduce is not None else res

    if b.backend != "c" or n == 1:
        return [one(i) for i in range(n)]
    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        return list(pool.map(one, range(n)))


def summary(names):
    """A ``reduce`` for :func:`simulate_batch`: peak absolute value and integral of the square of each named quantity.

    Returns ``{"peak": {name: max |v|}, "integral_sq": {name: integral of v^2 dt}}``
    (trapezoidal rule on the recorded times). Metric definitions of the
    thesis's tables belong to :mod:`modelgen.thesis.metrics`; this is the raw part.
    """
    names = tuple(names)

    def reduce(result: SimulationResult) -> dict:
        peak, isq = {}, {}
        for n in names:
            v = np.asarray(result[n])
            peak[n] = float(np.max(np.abs(v)))
            isq[n] = float(np.trapezoid(v * v, result.t)) if hasattr(np, "trapezoid") else float(np.trapz(v * v, result.t))
        return {"peak": peak, "integral_sq": isq}

    return reduce
