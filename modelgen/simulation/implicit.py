"""Implicit stiff methods (scipy's Radau and BDF) on either backend, their Newton matrix the closed loop of the generated Jacobian.

The closed loop ``dy = g(t, y)`` is the backend's (for the compiled model,
the generated ``system_rhs``: one C call per evaluation, the road evaluated
in C); the Newton matrix is the closed loop (:func:`~modelgen.linear.system.closed_loop`)
of the linearisation ``(df/dx, df/du)`` at the present point: ``df/dx``
from the generated analytic Jacobian, ``df/du`` by forward differences (the
only derivative the generated code does not give, and one that affects
only Newton's convergence, not the solution). The run is restarted where
a tyre meets or leaves the road feature, so that no step straddles a kink
of the forcing. Road heights are set from the road, never integrated.

Where the hydraulic vehicle is stiff: with the default flow compensation
the load-pressure equation is exactly ``F_out' = (F_des - F_out)/tau_h``
and the hydraulics are not stiff; without it (``compensation="none"``) the
piston flow is a hydraulic spring ``k_3 A_p^2`` = 1.2e7 N/m against the
wheel masses: stiff. In the closed loop the fastest dynamics are vehicle
4's observer poles near -2253 1/s.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import ParameterError, SimulationError
from ..linear.system import LinearSystem, closed_loop
from ..validation import check_shape, finite_float, positive_int
from .methods import Method
from .problem import MAX_STEPS

__all__ = ["Implicit"]

_SOLVERS = {"radau": "Radau", "bdf": "BDF"}


def _rtol(name, value):
    v = finite_float(name, value, positive=True)
    if v >= 1:
        raise ParameterError(f"`{name}` must be below 1 (got {v!r})")
    return v


def _atol(name, value):
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = np.full(2, np.nan)        # not numbers: refused below with the one wording
    if arr.ndim > 1 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ParameterError(f"`{name}` must be a positive number or a 1-D array of them")
    return arr if arr.ndim else float(arr)


class Implicit(Method):
    """scipy's ``Radau`` (implicit Runge-Kutta, L-stable, order 5) or ``BDF``, with the generated Jacobian.

    Options: ``rtol`` (in (0, 1)); ``atol`` (a number or one per state of
    ``(x, xc)``; by default ``rtol`` times a typical size: 10 mrad for the
    body angles and their rates, 1 mm and 1 mm/s for the rest, and a state's
    own size where it starts above 1e3, as pressures do); ``max_steps``
    (solver steps over the whole run). ``dt`` is optional: outputs at its
    multiples (and ``t_end``) from the solver's dense output; without it,
    at the solver's own steps.
    """

    needs_dt = False
    dt_meaning = "the output interval, s (optional)"
    fixed_steps = False
    dt_is_step = False
    options = {"rtol": (1e-6, _rtol), "atol": (None, _atol),
               "max_steps": (MAX_STEPS, lambda n, v: positive_int(n, v))}

    def __init__(self, name):
        self.name = name
        self.solver = _SOLVERS[name]

    def runs_in_python(self, backend) -> bool:
        return True

    def run(self, problem, stop=None):
        import scipy.integrate

        b, o = problem.model, problem.options
        n_x = b.n_x
        road_idx = [i for i in b.road_states if i >= 0]
        g = b.system_rhs(problem) if problem.road_kind is not None else _python_loop(problem)
        nfev = {"g": 0, "jac_rhs": 0}

        def fun(t, y):
            nfev["g"] += 1
            return g(t, y)

        def state_at(t, y):
            x = np.array(y[:n_x], dtype=float)
            if road_idx:
                x[road_idx] = problem.heights(t)[:len(road_idx)]
            xc = y[n_x:]
            return x, xc, problem.control(x, xc)[0]

        M0 = np.array(problem.M)
        M0[:, road_idx] = 0.0            # road heights are known functions of time here: no derivative through them
        ctrl = problem.controller
        ctrl0 = None if ctrl is None else type(ctrl)(M=M0, Dc=ctrl.Dc, Ac=ctrl.Ac, Bc=ctrl.Bc, Cc=ctrl.Cc,
                                                     state_names=ctrl.state_names)

        def jacobian(t, y):
            x, _, u = state_at(t, y)
            w = problem.inputs(t)
            Jx = np.nan_to_num(b.jacobian(t, x, u, w, problem.p), nan=0.0, posinf=1e30, neginf=-1e30)
            Ju = b.input_jacobian(t, x, u, w, problem.p)
            nfev["jac_rhs"] += b.n_u + 1
            plant = LinearSystem(Jx, Ju, np.zeros((0, n_x)), np.zeros((0, b.n_u)), b.state_names, b.input_names,
                                 (), control_inputs=b.input_names)
            J = np.array(closed_loop(plant, ctrl0, outputs=()).A)
            J[road_idx, :] = 0.0
            J[:, road_idx] = 0.0
            return J

        y = np.array(problem.y0)
        if road_idx:
            y[road_idx] = problem.heights(0.0)[:len(road_idx)]
        atol = o["atol"]
        if atol is None:
            scale = np.full(y.size, 1e-3)
            scale[:n_x] = [1e-2 if s in ("phi", "theta", "phid", "thd") else 1e-3 for s in b.state_names]
            big = np.abs(y) > 1e3
            scale[big] = np.abs(y[big])
            atol = o["rtol"] * scale
        elif np.ndim(atol):
            check_shape("atol", atol, (y.size,))
        road = problem.road
        breaks = [0.0] + (road.breakpoints(problem.t_end) if road is not None else []) + [problem.t_end]
        grid = None
        if not np.isnan(problem.dt):
            grid = np.array([problem.grid(k) for k in range(problem.n_steps + 1)])
        solver_cls = getattr(scipy.integrate, self.solver)
        start = time.perf_counter()
        ts, ys = [0.0], [y.copy()]
        steps = njev = nlu = 0
        for t0, t1 in zip(breaks[:-1], breaks[1:]):
            solver = solver_cls(fun, t0, y, t1, rtol=o["rtol"], atol=atol, jac=jacobian)
            while solver.status == "running":
                if stop is not None and stop[0]:    # the batch's flag (Ctrl-C, or another run's failure)
                    raise KeyboardInterrupt(f"{b.name}: stopped at t = {solver.t:.6g} s")
                t_old = solver.t
                try:
                    message = solver.step()
                except (ValueError, np.linalg.LinAlgError) as exc:
                    # scipy's linear algebra refuses a Newton system that overflowed: the state blew up
                    raise SimulationError(f"{b.name}: {self.solver} failed at t = {solver.t:.6g} s: {exc}; the "
                                          f"state (largest |y| = {np.max(np.abs(solver.y)):.3g}) blew up") from None
                if solver.status == "failed" or not np.all(np.isfinite(solver.y)):
                    raise SimulationError(f"{b.name}: {self.solver} failed at t = {solver.t:.6g} s: "
                                          f"{message or 'the state is not finite'}")
                steps += 1
                if steps > o["max_steps"]:
                    raise SimulationError(f"{b.name}: more than max_steps = {o['max_steps']} steps before "
                                          f"t = {solver.t:.6g} s")
                if grid is None:
                    ts.append(solver.t)
                    ys.append(solver.y.copy())
                else:
                    sel = grid[(grid > t_old) & (grid <= solver.t)]
                    if sel.size:
                        dense = solver.dense_output()
                        ts.extend(sel)
                        ys.extend(dense(sel).T)
            njev, nlu = njev + solver.njev, nlu + solver.nlu
            y = solver.y
        seconds = time.perf_counter() - start
        t = np.array(ts)
        Y = np.array(ys)
        n_out = problem.out_index.size
        U = np.empty((t.size, b.n_u))
        out = np.empty((t.size, n_out))
        along = problem.road is not None and problem.road_kind is not None
        if along:
            # a road of the built-in kinds along the whole record at once (the same elementwise
            # arithmetic as a point at a time); any other disturbance is evaluated point by point
            if road_idx:
                Y[:, road_idx] = problem.heights(t)[:len(road_idx)].T
            W = problem.inputs(t).T
        for k, tk in enumerate(t):
            if stop is not None and stop[0]:    # the outputs too (a Python call each): a Ctrl-C ends them
                raise KeyboardInterrupt(f"{b.name}: stopped while its outputs were computed, at t = {tk:.6g} s")
            if along:
                x, xc = Y[k, :n_x], Y[k, n_x:]
                u = problem.control(x, xc)[0]
                w = W[k]
            else:
                x, xc, u = state_at(tk, Y[k])
                Y[k, :n_x] = x
                w = problem.inputs(tk)
            U[k] = u
            if n_out:
                values = b.outputs(tk, x, u, w, problem.p)
                out[k] = [values[name] for name in problem.out_names]
        return b.result(problem, t, Y, U, out, steps=steps, nfev=nfev["g"], njev=njev, seconds=seconds,
                        nlu=nlu, jacobian_rhs_evals=nfev["jac_rhs"], segments=len(breaks) - 1)


def _python_loop(problem):
    """The closed loop from the backend's point right-hand side, for disturbances only Python can evaluate."""
    b = problem.model
    n_x = b.n_x

    def g(t, y):
        x, xc = y[:n_x], y[n_x:]
        u, dxc = problem.control(x, xc)
        return np.concatenate([b.rhs(t, x, u, problem.inputs(t), problem.p), dxc])

    return g
