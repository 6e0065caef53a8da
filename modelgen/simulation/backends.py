"""The two backends a model runs on: the compiled C of its generated code, and the numpy reference from its sympy form."""

from __future__ import annotations

import math
from functools import cached_property, lru_cache

import numpy as np

from ..errors import ParameterError, ShapeError, SimulationError
from ..parameters import ParameterSet, values_key
from ..results import Columns, SimulationResult, SimulationStats, column_indexes
from ..validation import finite_array, finite_float
from .interrupt import interruptible
from .records import record_array

__all__ = ["Backend", "CompiledModel", "NumpyModel", "load", "numpy_model", "as_backend"]


class Backend:
    """What both backends share: the symbol orders, the parameter vector, failures and the result layout.

    A backend evaluates the model at a point (:meth:`rhs`, :meth:`jacobian`,
    :meth:`outputs`), the closed loop with a controller (:meth:`system_rhs`),
    and runs the fixed-step and adaptive loops (:meth:`run_loop`).
    """

    backend = "?"

    def __init__(self, meta: dict):
        self.name = meta["name"]
        self.state_names = tuple(meta["states"])
        self.input_names = tuple(meta["inputs"])
        self.road_input_names = tuple(meta["road_inputs"])
        self.road_states = tuple(int(i) for i in meta["road_states"])
        self.parameter_names = tuple(meta["parameters"])
        self.defaults = np.array(meta["defaults"], dtype=float)
        self.defaults.setflags(write=False)
        self.output_names = tuple(meta["outputs"])
        self.meta = meta
        self._vectors = {}          # validated parameter vectors, by a key of what was given (parameter_vector)

    n_x = property(lambda self: len(self.state_names))
    n_u = property(lambda self: len(self.input_names))
    n_w = property(lambda self: len(self.road_input_names))
    n_p = property(lambda self: len(self.parameter_names))

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}: {self.n_x} states, {self.n_u} inputs, {self.n_p} parameters)"

    @property
    def catalogue(self):
        """The model's parameter catalogue where the backend has it (the numpy backend), else ``None``."""
        return None

    def parameter_vector(self, params=None) -> np.ndarray:
        """The parameter vector in this model's order from ``None`` (defaults), a ParameterSet, a dict of changes, or an array.

        A vector met before is reused (checking every rule took a millisecond per point along a trajectory;
        the 4,096 last ones are kept: a batch or a sweep chunk checks each run's vector again for its step).
        """
        key = values_key(params)
        hit = self._vectors.get(key) if key is not None else None
        if hit is not None and hit[0] is self.catalogue:
            return hit[1].copy()
        vec = self._checked_vector(params)
        if key is not None:
            self._vectors = {} if len(self._vectors) >= 4096 else self._vectors
            self._vectors[key] = (self.catalogue, vec.copy())
        return vec

    def _checked_vector(self, params):
        if params is None:
            return self.defaults.copy()
        catalogue = self.catalogue
        if isinstance(params, ParameterSet):
            names = tuple(params)
            if set(names) != set(self.parameter_names):
                missing = sorted(set(self.parameter_names) - set(names))
                extra = sorted(set(names) - set(self.parameter_names))
                raise ParameterError(f"`params` is a ParameterSet of {params.catalogue.title!r}, not of model "
                                     f"{self.name!r} (missing {missing}, unknown {extra})")
            if catalogue is not None and params.catalogue is not catalogue:
                params = ParameterSet(catalogue, dict(params))      # this model's rules, not the set's own
            return finite_array("params", [params[n] for n in self.parameter_names], (self.n_p,))
        if isinstance(params, dict):
            unknown = sorted(set(params) - set(self.parameter_names))
            if unknown:
                raise ParameterError(f"unknown parameters {unknown} for model {self.name!r}")
            if catalogue is not None:
                return self._checked_vector(catalogue.defaults().replace(**params))
            vec = self.defaults.copy()
            for k, v in params.items():
                vec[self.parameter_names.index(k)] = finite_float(f"params[{k!r}]", v)
            return vec
        vec = finite_array("params", params, (self.n_p,))
        if catalogue is not None and set(catalogue) == set(self.parameter_names):
            # the catalogue's defaults met their rules when declared: only the values that differ are checked
            d = np.array([float(catalogue[n].value) for n in self.parameter_names])
            changed = (vec != d) | (np.signbit(vec) != np.signbit(d))
            return self._checked_vector(ParameterSet(catalogue, {n: v for n, v, c in zip(self.parameter_names, vec, changed)
                                                                 if c}))
        if catalogue is not None:
            return self._checked_vector(catalogue.defaults().replace(**dict(zip(self.parameter_names, vec))))
        return vec

    def _point(self, t, x, u, w, p):
        t = finite_float("t", t)
        x = finite_array("x", x, (self.n_x,))
        u = finite_array("u", np.zeros(self.n_u) if u is None else u, (self.n_u,))
        w = finite_array("w", np.zeros(self.n_w) if w is None else w, (self.n_w,))
        return t, x, u, w, self.parameter_vector(p)

    def input_jacobian(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        """``df/du`` (n_x, n_u) by forward differences of :meth:`rhs` (the generated code gives ``df/dx`` only)."""
        t, x, u, w, p = self._point(t, x, u, w, params)
        f = getattr(self, "_rhs_checked", self.rhs)                 # the arguments are checked once, here
        f0 = f(t, x, u, w, p)
        J = np.empty((self.n_x, self.n_u))
        with np.errstate(invalid="ignore", over="ignore"):      # an overflowing f gives non-finite columns
            for k in range(self.n_u):
                h = 1e-7 * max(1.0, abs(u[k]))
                du = u.copy()
                du[k] += h
                J[:, k] = (f(t, x, du, w, p) - f0) / h
        return J

    # Results -------------------------------------------------------------------
    def result(self, problem, t, y, u, out, *, steps, rejected=0, nfev=0, njev=0, seconds=0.0, memo=None, **info):
        """The :class:`SimulationResult` of a run of ``problem``: states by name, outputs, the fixed statistics.

        ``memo``: a dict a caller keeps while it makes many runs' results at once (a kernel call) and their
        problems are alive: runs with the same names share one column index, runs with the same counts one
        (immutable) :class:`SimulationStats`.
        """
        memo = {} if memo is None else memo
        names = (id(problem.controller_states), id(problem.out_names))
        if names not in memo:
            memo[names] = column_indexes(self.state_names + tuple(problem.controller_states), problem.out_names,
                                         self.input_names)
        s_index, o_index = memo[names]
        counts = (problem.method.name, int(steps), int(rejected), int(nfev), int(njev), float(seconds))
        if counts not in memo:
            memo[counts] = SimulationStats(counts[0], self.backend, *counts[1:])
        # the columns: views of y, out and u when read
        return SimulationResult.from_fields(t, Columns(s_index, (y,)), Columns(o_index, (out, u)), memo[counts],
                                            {"model": self.name, "dt": problem.dt, "t_end": problem.t_end, **info})

    def failure(self, problem, code, t, index, value):
        """Raise the :class:`SimulationError` for status ``code`` of a run stopped at ``t`` by state ``index``."""
        names = self.state_names + problem.controller_states
        what = names[index] if 0 <= index < len(names) else "?"
        o = problem.options
        if code == 2:
            why = ("the right-hand side is not a number there (a 0/0, the root or log of a negative, a division by a "
                   "zero parameter?), or an unstable controller or a step too large took it there" if value != value
                   else "an unstable controller, or a step too large for the fastest dynamics? If the state really "
                        "grows that large, raise the limit: `blowup=` (by default 1e6 times the largest initial "
                        "|value|, at least 1e6)")
            raise SimulationError(f"{self.name}: the simulation blew up at t = {t:.6g} s: state {what!r} = "
                                  f"{value!r} (limit +-{o['blowup']:g}); {why}")
        if code == 3:
            raise SimulationError(f"{self.name}: the adaptive step fell below h_min = {h_min(problem):g} s at "
                                  f"t = {t:.6g} s (state {what!r} = {value!r})")
        if code == 4:
            raise SimulationError(f"{self.name}: more than max_steps = {o['max_steps']} steps before t = {t:.6g} s")
        if code == 5:
            raise SimulationError(f"{self.name}: the simulator could not allocate its work arrays")
        if code == 6:
            raise KeyboardInterrupt(f"{self.name}: stopped at t = {t:.6g} s")
        if code == 7:
            raise ShapeError(f"{self.name}: the generated C refused arrays whose sizes do not match the model "
                             f"(y0 {problem.y0.shape}, M {problem.M.shape}, Ac {problem.Ac.shape})")
        raise SimulationError(f"{self.name}: the C simulator refused its input (status {code}); "
                              f"this is a bug of the wrapper, which should have refused it first")


def h_min(problem) -> float:
    """The adaptive method's smallest step: the ``h_min`` option, else 1e-9 of the first output interval
    (``dt``, or ``t_end`` when ``dt`` is longer)."""
    return problem.options.get("h_min") or min(problem.dt, problem.t_end) * 1e-9


# The compiled backend ----------------------------------------------------------

def compiled_catalogue(meta: dict):
    """The :class:`~modelgen.parameters.Catalogue` of a compiled model from its metadata, so that its parameters
    meet the same rules on the compiled path as on the numpy one.

    The metadata's ``"rules"`` and ``"units"`` lists (one entry per parameter,
    written from the model's catalogue) are used as they are. Without them
    (metadata written before they were), a registered model
    (:data:`~modelgen.symbolic.registry.MODELS`) takes each parameter's rule and
    unit from the specs its catalogue is made of (Appendix A and the extras of
    the semi-active and hydraulic variants), without building its sympy form,
    and any other model's parameters are only required to be finite and within
    the bounds of :mod:`modelgen.parameters`.
    The defaults are the metadata's, which the generated code was built with.
    """
    from ..parameters import catalogue_from_names

    names, defaults, rules, units = meta["parameters"], meta["defaults"], meta.get("rules"), meta.get("units")
    specs = ()
    from ..symbolic.registry import MODELS
    if meta["name"] in MODELS:                  # their descriptions (and, in metadata of before, rules and units)
        from ..parameters import AD_PARALLEL, AD_PASSIVE_TARGET, APPENDIX_A, C_LOW, HYDRAULIC_SPECS
        specs = (*APPENDIX_A.values(), C_LOW, AD_PARALLEL, AD_PASSIVE_TARGET, *HYDRAULIC_SPECS)
    return catalogue_from_names(f"{meta['name']} (compiled)", names, defaults, specs, rules, units)


def _nonempty(a):
    """C needs a valid pointer even for an empty array."""
    return a if a.size else np.zeros(1, dtype=a.dtype)


class CompiledModel(Backend):
    """A model compiled from its generated C (see :func:`load`): right-hand side, Jacobian, outputs and the loops."""

    backend = "c"

    def __init__(self, extension):
        super().__init__(extension.meta)
        self.extension = extension
        self._ffi = extension.ffi
        self._lib = extension.lib
        self._f = {k: getattr(self._lib, f"{self.name}_{k}")
                   for k in ("rhs", "jacobian", "outputs", "simulate", "system_rhs", "road", "system_sizes_ok",
                             "loop_matrix", "loop_eigenvalues", "simulate_lanes", "lanes_sizes_ok", "sincos", "lanes_sincos",
                             "lanes_isa", "loop_eigenvalues_lanes", "simulate_blocks", "loop_eigenvalues_blocks")}

    @cached_property
    def catalogue(self):
        """The model's parameter rules, without its sympy form: the metadata's ``rules`` where the generated
        ``meta.json`` carries them, else the catalogues of the registered models (see :func:`compiled_catalogue`)."""
        return compiled_catalogue(self.meta)

    def _ptr(self, arr, kind="double"):
        return self._ffi.from_buffer(f"{kind}[]", _nonempty(arr), require_writable=False)

    def _out(self, arr):
        return self._ffi.from_buffer("double[]", arr)

    def rhs(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        """``f(t, x, u, w, p)`` from the generated C."""
        return self._rhs_checked(*self._point(t, x, u, w, params))

    def _rhs_checked(self, t, x, u, w, p) -> np.ndarray:
        dx = np.empty(max(self.n_x, 1))
        self._f["rhs"](t, self._ptr(x), self._ptr(u), self._ptr(w), self._ptr(p), self._out(dx))
        return dx[:self.n_x]

    def jacobian(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        """``df/dx`` (n_x, n_x) from the generated analytic Jacobian."""
        t, x, u, w, p = self._point(t, x, u, w, params)
        jac = np.empty((self.n_x, self.n_x))
        self._f["jacobian"](t, self._ptr(x), self._ptr(u), self._ptr(w), self._ptr(p), self._out(_nonempty(jac)))
        return jac

    def outputs(self, t, x, u=None, w=None, params=None) -> dict:
        """The named outputs at one point."""
        t, x, u, w, p = self._point(t, x, u, w, params)
        out = np.empty(max(len(self.output_names), 1))
        self._f["outputs"](t, self._ptr(x), self._ptr(u), self._ptr(w), self._ptr(p), self._out(out))
        return dict(zip(self.output_names, out))

    def _system(self, problem, keep):
        mats = (problem.M, problem.Dc, problem.Ac, problem.Bc, problem.Cc)
        for k, a in zip(("M", "Dc", "Ac", "Bc", "Cc"), mats):
            if a.ndim != 2:
                raise ShapeError(f"`{k}` must be 2-dimensional (found shape {a.shape})")
        held = [_nonempty(a) for a in (problem.p, problem.road_params, *mats)]
        keep.append(held)
        M, Dc, Ac, Bc, Cc = mats
        sys_ = self._ffi.new(f"{self.name}_system *")
        sys_.p, sys_.road, sys_.M, sys_.Dc, sys_.Ac, sys_.Bc, sys_.Cc = map(self._ptr, held)
        sys_.road_kind, sys_.n_road, sys_.n_p = problem.road_kind, problem.road_params.size, problem.p.size
        sys_.ny, sys_.nc = M.shape[0], Ac.shape[0]
        sys_.M_rows, sys_.M_cols, sys_.Dc_rows, sys_.Dc_cols = *M.shape, *Dc.shape
        sys_.Ac_rows, sys_.Ac_cols, sys_.Bc_rows, sys_.Bc_cols, sys_.Cc_rows, sys_.Cc_cols = *Ac.shape, *Bc.shape, *Cc.shape
        if not self._f["system_sizes_ok"](sys_):
            raise ShapeError(f"{self.name}: the controller's matrices do not fit the model "
                             f"(M {problem.M.shape}, Dc {problem.Dc.shape}, Ac {problem.Ac.shape}, "
                             f"Bc {problem.Bc.shape}, Cc {problem.Cc.shape}, p {problem.p.shape}); "
                             f"the generated C refuses them")
        return sys_

    def system_rhs(self, problem):
        """The compiled closed-loop right-hand side ``dy = g(t, y)`` of ``problem`` (one C call per evaluation).

        For a Python-driven integrator (the implicit methods); the fixed-step
        and adaptive loops call C once per simulation (:meth:`run_loop`).
        """
        keep = []
        sys_ = self._system(problem, keep)
        n = problem.y0.size
        f, ffi = self._f["system_rhs"], self._ffi

        def g(t, y):
            y = np.ascontiguousarray(y, dtype=np.float64)
            if y.shape != (n,):
                raise ShapeError(f"`y`: expected shape ({n},) but found {y.shape}")
            dy = np.empty(max(n, 1))
            f(sys_, float(t), ffi.from_buffer("double[]", _nonempty(y)), ffi.from_buffer("double[]", dy))
            return dy[:n]

        g._keep = (keep, sys_)
        return g

    def run_loop(self, problem, stop=None) -> SimulationResult:
        """Run a fixed-step or adaptive problem in C: one call, the GIL released while it runs.

        ``stop`` (an int32 array of one entry) stops the run when set nonzero; in the
        main thread without one, the call runs in a worker thread so that Ctrl-C sets it
        and the run ends within milliseconds, leaving nothing behind (KeyboardInterrupt).
        """
        import threading
        import time

        ffi = self._ffi
        keep = []
        sys_ = self._system(problem, keep)
        o = problem.options
        opt = ffi.new(f"{self.name}_options *")
        opt.method, opt.t_end, opt.dt, opt.n_steps = problem.method.code, problem.t_end, problem.dt, problem.n_steps
        opt.record_every = o["record_every"]
        opt.rtol, opt.atol = o.get("rtol", 1e-6), o.get("atol", 1e-9)
        opt.h_min = h_min(problem)
        opt.max_steps, opt.blowup = o["max_steps"], o["blowup"]
        opt.n_y0 = problem.y0.size
        flag = np.zeros(1, dtype=np.int32) if stop is None else stop
        keep.append(flag)
        opt.stop = ffi.from_buffer("int32_t[]", flag, require_writable=False)
        n, n_rec, n_out = problem.y0.size, problem.n_records, problem.out_index.size
        t, y, u, out = (record_array(shape) for shape in (n_rec, (n_rec, n), (n_rec, self.n_u), (n_rec, n_out)))
        rec = ffi.new(f"{self.name}_record *")
        rec.n_rec = n_rec
        bufs = [_nonempty(a) for a in (t, y, u, out)]
        keep.append(bufs)
        rec.t, rec.y, rec.u, rec.out = (ffi.from_buffer("double[]", b) for b in bufs)
        rec.n_y, rec.n_u = y.shape[1], u.shape[1]
        rec.n_out = n_out
        rec.out_index = ffi.from_buffer("int64_t[]", _nonempty(problem.out_index), require_writable=False)
        st = ffi.new(f"{self.name}_status *")
        call = lambda: self._f["simulate"](sys_, opt, self._ptr(problem.y0), rec, st)
        start = time.perf_counter()
        if stop is None and threading.current_thread() is threading.main_thread():
            code = interruptible(call, flag)
        else:
            code = call()
        seconds = time.perf_counter() - start
        if code != 0:
            self.failure(problem, code, st.bad_time, st.bad_index, st.bad_value)
        k = st.n_recorded
        return self.result(problem, t[:k], y[:k], u[:k], out[:k] if n_out else np.empty((k, 0)),
                           steps=st.steps, rejected=st.rejected, nfev=st.rhs_evals, seconds=seconds)


def load(model="vehicle7dof", *, verbose=True, **build_options) -> CompiledModel:
    """The compiled model ``model``: a registered name (built from ``generated/<name>``) or any Model, built on first use.

    A :class:`~modelgen.symbolic.model.Model` is rendered in memory and
    compiled into the cache, keyed by the content of its generated C (its
    expressions, parameters, outputs, the templates) and the compiler and
    flags, never by its name alone.

    Raises
    ------
    BuildError
        If there is no C compiler (the message says how to install one; the
        numpy backend, :func:`numpy_model`, still works) or it fails.
    """
    from ..codegen.build import load_extension

    if isinstance(model, Backend):
        model = getattr(model, "model", model.name)
    if not isinstance(model, str) and not (hasattr(model, "rhs") and hasattr(model, "catalogue")):
        raise ParameterError(f"`model` must be a model name or a Model (got {type(model).__name__})")
    return CompiledModel(load_extension(model, verbose=verbose, **build_options))


# The numpy reference backend -------------------------------------------------

class NumpyModel(Backend):
    """The reference backend: the sympy model through ``lambdify`` and the same integrators in numpy.

    Slow (one Python call per stage) but independent of the generated C; it
    reads the disturbance through the road or input objects' own methods.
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

    @property
    def catalogue(self):
        return self.model.catalogue

    @cached_property
    def _functions(self):
        import sympy as sp

        from ..codegen.render import state_jacobian
        from ..symbolic.model import TIME, lambdified

        m = self.model
        args = [TIME, list(m.states), list(m.inputs), list(m.road_inputs), list(m.parameters)]
        return (lambdified(args, list(m.rhs)), lambdified(args, state_jacobian(m)),
                lambdified(args, list(m.outputs.values())))

    def _call(self, k, t, x, u, w, p):
        u = np.zeros(self.n_u) if u is None else u
        w = np.zeros(self.n_w) if w is None else w
        p = p if isinstance(p, np.ndarray) and p.shape == (self.n_p,) else self.parameter_vector(p)
        return np.array(self._functions[k](float(t), x, u, w, p), dtype=float)

    def rhs(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        return self._call(0, t, x, u, w, params).reshape(self.n_x)

    def jacobian(self, t, x, u=None, w=None, params=None) -> np.ndarray:
        return self._call(1, t, x, u, w, params).reshape(self.n_x, self.n_x)

    def outputs(self, t, x, u=None, w=None, params=None) -> dict:
        return dict(zip(self.output_names, self._call(2, t, x, u, w, params).reshape(-1)))

    def _pieces(self, problem):
        nx = self.n_x
        pairs = [(j, i) for j, i in enumerate(self.road_states) if i >= 0]
        rhs = self._functions[0]
        heights, inputs = problem.heights, problem.inputs

        def state(t, y):
            x = y[:nx].copy()
            if pairs:
                h = heights(t)
                for j, i in pairs:
                    x[i] = h[j]
            return x, inputs(t)

        control = problem.control

        def g(t, y):
            x, r = state(t, y)
            u, dxc = control(x, y[nx:])
            dx = np.array(rhs(t, x, u, r, problem.p), dtype=float).reshape(nx)
            for _, i in pairs:
                dx[i] = 0.0
            return np.concatenate([dx, dxc])

        def set_road(t, y):
            if pairs:
                h = heights(t)
                for j, i in pairs:
                    y[i] = h[j]

        return state, control, g, set_road, [i for _, i in pairs]

    def system_rhs(self, problem):
        """The closed-loop right-hand side ``dy = g(t, y)`` of ``problem`` in numpy."""
        return self._pieces(problem)[2]

    def run_loop(self, problem, stop=None) -> SimulationResult:
        """Run a fixed-step or adaptive problem step by step in numpy: the same arithmetic as the C loop."""
        import time

        state, control, g, set_road, road_idx = self._pieces(problem)
        out_fn = self._functions[2]
        o, code = problem.options, problem.method.code
        n, nx = problem.y0.size, self.n_x
        mask = np.ones(n, dtype=bool)
        mask[road_idx] = False
        rows_t, rows_y, rows_u, rows_out = [], [], [], []
        counts = {"steps": 0, "rejected": 0, "nfev": 0}
        blowup, h_smallest = o["blowup"], h_min(problem)

        def record(t, y):
            x, r = state(t, y)
            u, _ = control(x, y[nx:])
            rows_t.append(t)
            rows_y.append(y.copy())
            rows_u.append(u)
            if problem.out_index.size:
                rows_out.append(np.array(out_fn(t, x, u, r, problem.p), dtype=float).reshape(-1)[problem.out_index])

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
            ok = np.abs(y) <= blowup
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                self.failure(problem, 2, t, i, float(y[i]))

        start = time.perf_counter()
        y = problem.y0.copy()
        set_road(0.0, y)
        record(0.0, y)
        h = problem.dt
        for step in range(problem.n_steps):
            t0, t1 = problem.grid(step), problem.grid(step + 1)
            if stop is not None and stop[0]:
                raise KeyboardInterrupt(f"{self.name}: stopped at t = {t0:.6g} s")
            if code in (0, 1):
                y = rk4(t0, t1 - t0, y) if code == 0 else km(t0, t1 - t0, y)[0]
                counts["nfev"] += problem.method.stages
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
                    counts["nfev"] += 5
                    scale = o["atol"] + o["rtol"] * np.maximum(np.abs(y), np.abs(ynew))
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
                        if h < h_smallest:
                            bad_i = np.flatnonzero(~(np.abs(err) <= scale) & mask)
                            i = int(bad_i[0]) if bad_i.size else -1
                            self.failure(problem, 3, t, i, float(ynew[i]) if i >= 0 else math.nan)
                    if counts["steps"] + counts["rejected"] >= o["max_steps"]:
                        self.failure(problem, 4, t, -1, math.nan)
            if (step + 1) % o["record_every"] == 0 or step + 1 == problem.n_steps:
                record(t1, y)
        seconds = time.perf_counter() - start
        k = len(rows_t)
        out = np.array(rows_out) if problem.out_index.size else np.empty((k, 0))
        return self.result(problem, np.array(rows_t), np.array(rows_y), np.array(rows_u).reshape(k, self.n_u), out,
                           seconds=seconds, **counts)


def numpy_model(model) -> NumpyModel:
    """The numpy reference backend of ``model`` (a :class:`~modelgen.symbolic.model.Model` or a registered name).

    One backend per model object, so that its lambdified functions are made once.
    """
    if isinstance(model, str):
        from ..symbolic.registry import model_factory
        model = model_factory(model)()
    return _numpy_model(model)


@lru_cache(maxsize=64)
def _numpy_model(model) -> NumpyModel:
    return NumpyModel(model)


def as_backend(model, backend=None, default="c") -> Backend:
    """``model`` (a registered name, a sympy Model or a backend) on ``backend`` (``None``: what ``model`` is, or ``default``)."""
    if backend not in (None, "c", "numpy"):
        raise ParameterError(f"unknown `backend` {backend!r} (known: 'c', 'numpy')")
    if isinstance(model, Backend):
        if backend is None or backend == model.backend:
            return model
        source = getattr(model, "model", model.name)
        return load(source) if backend == "c" else numpy_model(source)
    if isinstance(model, str) or (hasattr(model, "rhs") and hasattr(model, "catalogue")):
        return numpy_model(model) if (backend or default) == "numpy" else load(model)
    raise ParameterError(f"`model` must be a model name, a Model or a loaded model (got {type(model).__name__})")
