"""The contract every integration method keeps, and the fixed-step and adaptive loops of the generated C and of numpy."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..codegen.constants import METHOD_CODES, STATUS
from ..errors import ParameterError
from ..validation import finite_float, positive_int
from .problem import MAX_STEPS

__all__ = ["Method", "FixedStep", "AdaptiveKuttaMerson", "stability_function", "largest_stable_step",
           "n_loop", "loop_matrix_c", "loop_eigenvalues_c", "loop_matrix_numpy", "positive_option", "integer_option",
           "HALF_DISK", "WITHIN"]


def positive_option(name, value):
    return finite_float(name, value, positive=True)


def integer_option(name, value):
    return positive_int(name, value)


def _optional_positive(name, value):
    return None if value is None else finite_float(name, value, positive=True)


class Method:
    """An integration method: what it takes and how it runs a validated :class:`~modelgen.simulation.problem.Problem`.

    A subclass provides
    ----------------------
    name : str
        Its key in :data:`modelgen.simulation.METHODS`.
    options : dict
        ``{option: (default, check)}``: every option it takes, ``check(name,
        value)`` returning the validated value; any other option is refused.
    needs_dt : bool
        Whether ``dt`` is required; ``dt_meaning`` says what it is.
    dt_is_step : bool
        Whether ``dt`` is the integration step itself (a road feature shorter
        than it is refused), or only where results are recorded.
    fixed_steps : bool
        Whether ``t_end / dt`` steps are taken and recorded (the step limit
        and the memory estimate apply before the run).
    backends : tuple of str
        The backends it runs on; ``default_backend`` when none is asked for.
    run(problem, stop=None) -> SimulationResult
        ``stop``: an int32 array of one entry that ends the run when set
        (a batch's Ctrl-C); a Python-driven method is interruptible anyway.
    """

    name = "?"
    options: dict = {}
    needs_dt = True
    dt_meaning = "the fixed step, s"
    dt_is_step = True
    fixed_steps = True
    backends = ("c", "numpy")
    default_backend = "c"

    def check_options(self, given: dict) -> dict:
        unknown = sorted(set(given) - set(self.options))
        if unknown:
            takes = ", ".join(self.options) or "no options"
            raise ParameterError(f"method {self.name!r} does not take {', '.join(map(repr, unknown))} "
                                 f"(it takes: {takes})")
        out = {}
        for key, (default, check) in self.options.items():
            out[key] = check(key, given[key]) if key in given else default
        return out

    def check_backend(self, backend: str) -> None:
        if backend not in self.backends:
            raise ParameterError(f"method {self.name!r} runs on the {' or '.join(self.backends)} backend, "
                                 f"not {backend!r}")

    def runs_in_python(self, backend) -> bool:
        """Whether the disturbance is evaluated in Python (any object with ``inputs(t)`` then works)."""
        return backend.backend != "c"

    def check_controller(self, controller) -> None:
        """Refuse a controller this method cannot run (all methods run a LinearController)."""

    def output_known(self, model, name) -> bool:
        """Whether ``name`` is an output this method computes beyond the model's own."""
        return False

    def run(self, problem, stop=None):
        raise NotImplementedError

    def __repr__(self):
        return f"<method {self.name!r}>"


_LOOP_OPTIONS = {
    "record_every": (1, integer_option),
    "max_steps": (MAX_STEPS, integer_option),
    "blowup": (None, _optional_positive),
}


#: Butcher tableaux ``(A, b)`` of the explicit methods, for their stability functions.
_TABLEAUX = {
    "rk4": (np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]]),
            np.array([1, 2, 2, 1]) / 6),
    "kutta-merson": (np.array([[0, 0, 0, 0, 0], [1 / 3, 0, 0, 0, 0], [1 / 6, 1 / 6, 0, 0, 0],
                               [1 / 8, 0, 3 / 8, 0, 0], [1 / 2, 0, -3 / 2, 2, 0]]),
                     np.array([1 / 6, 0, 0, 2 / 3, 1 / 6])),
}


@lru_cache(maxsize=None)
def _stability_polynomial(method: str):
    """The coefficients ``c`` of ``R(z) = sum_k c[k] z^k`` for an explicit tableau, else ``None``.

    With ``A`` strictly lower triangular, ``(I - zA)^-1 = sum_{k<s} (zA)^k`` exactly, so
    ``R(z) = 1 + z b^T (I - zA)^-1 1 = 1 + sum_{k<s} (b^T A^k 1) z^(k+1)``.
    """
    A, b = _TABLEAUX[method]
    if np.any(np.triu(A) != 0):
        return None
    coeffs, v = [1.0], np.ones(len(b))
    for _ in range(len(b)):
        coeffs.append(float(b @ v))
        v = A @ v
    return np.array(coeffs)


def stability_function(method: str, z) -> np.ndarray:
    """``R(z)`` of ``method``: one step of ``y' = lambda y`` multiplies ``y`` by ``R(lambda h)``."""
    A, b = _TABLEAUX[method]
    z = np.atleast_1d(np.asarray(z, dtype=complex))
    poly = _stability_polynomial(method)
    if poly is not None:                  # explicit: a polynomial, evaluated for every z at once (Horner)
        out = np.zeros(z.shape, dtype=complex)
        for c in poly[::-1]:
            out = out * z + c
        return out
    s = len(b)
    out = np.empty(z.shape, dtype=complex)
    for i, zi in enumerate(z.ravel()):
        k = np.linalg.solve(np.eye(s) - zi * A, np.ones(s))
        out.ravel()[i] = 1 + zi * b @ k
    return out


def _grows(method: str, lam, h) -> np.ndarray:
    """Where a decaying mode ``lam`` (any shape; ``h`` broadcast against it) is amplified by a step ``h``."""
    lam = np.asarray(lam)
    z = lam * h
    growth = np.abs(stability_function(method, z.ravel())).reshape(z.shape)
    return ~(growth <= 1 + 1e-12) & (lam.real < 0)     # NaN counts as growth


def largest_stable_step(method: str, eigenvalues, dt: float) -> float:
    """The largest step ``<= dt`` whose ``|R(lambda h)| <= 1`` for every decaying ``lambda`` (bisection)."""
    lam = np.asarray([e for e in eigenvalues if e.real < 0])
    if lam.size == 0:
        return dt
    stable = lambda h: not bool(np.any(_grows(method, lam, h)))
    if stable(dt):
        return dt
    lo, hi = 0.0, dt
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def n_loop(problem) -> int:
    """The order of the closed loop of ``problem`` without its road heights (the size of its loop matrix)."""
    return problem.y0.size - sum(1 for i in problem.model.road_states if i >= 0)


def _loop_call(problem, name, *outputs):
    """``<model>_<name>(system, y0, n_y0, *outputs)`` of a compiled model's run: its status code."""
    b = problem.model
    keep = []
    sys_ = b._system(problem, keep)
    return b._f[name](sys_, b._ptr(problem.y0), problem.y0.size, *outputs)


def loop_matrix_c(problem) -> np.ndarray:
    """:func:`loop_matrix_numpy` of a compiled model's run, in one call of its generated ``<model>_loop_matrix``."""
    b, n = problem.model, n_loop(problem)
    A = np.empty((n, n))
    code = _loop_call(problem, "loop_matrix", b._out(A if A.size else np.empty(1)), A.size)
    if code != STATUS["ok"]:
        b.failure(problem, code, 0.0, -1, 0.0)
    return A


class _Within:
    """The step check's verdict where no eigenvalue was needed: every mode of the loop lies in the method's
    stable half-disk (:data:`HALF_DISK`)."""

    def __repr__(self):
        return "WITHIN"


#: :func:`loop_eigenvalues_c`'s answer when the loop's spectral bound puts every mode within the half-disk.
WITHIN = _Within()

#: The radius r of a closed half-disk ``{|z| <= r, Re z <= 0}`` inside each explicit method's stability region
#: ``|R(z)| <= 1``: the largest such radii are 2.6156 (rk4) and 3.0355 (kutta-merson), found by bisection on
#: the half-disk's boundary (the maximum of ``|R|`` over it, an analytic function's); a margin below them.
#: A loop matrix A whose bound ``sqrt(||A^2||_inf) >= rho(A)`` times the step is at most r has no decaying
#: mode a step amplifies, and its eigenvalues are not computed (the bound costs n^3 multiplications, the QR
#: iteration some ten times that).
HALF_DISK = {"rk4": 2.5, "kutta-merson": 2.9}


def loop_eigenvalues_c(problem, bound=-1.0):
    """The eigenvalues of :func:`loop_matrix_c`, computed in the generated C (EISPACK's QR; no GIL held);
    ``None`` when its QR iteration gave up (the caller then takes numpy's); :data:`WITHIN`, without computing
    them, when the matrix's spectral bound ``sqrt(||A^2||_inf)`` is at most ``bound`` (negative: never)."""
    b, n = problem.model, n_loop(problem)
    re, im = np.empty(max(n, 1)), np.empty(max(n, 1))
    code = _loop_call(problem, "loop_eigenvalues", b._out(re), b._out(im), n, float(bound))
    if code == STATUS["within"]:
        return WITHIN
    if code == STATUS["bad_input"]:
        return None
    if code != STATUS["ok"]:
        b.failure(problem, code, 0.0, -1, 0.0)
    return (re + 1j * im)[:n]


def loop_matrix_numpy(problem) -> np.ndarray:
    """The closed loop of ``problem`` linearised at its start, road heights left out, in numpy (any backend).

    ``[[J_x - J_u Dc M, -J_u Cc], [Bc M, Ac]]`` (eq 3.52 with the controller the loop runs), ``J_x`` the
    analytic Jacobian and ``J_u`` forward differences, their non-finite entries 0.
    """
    b = problem.model
    n_x = b.n_x
    x0 = np.array(problem.y0[:n_x])
    road = [i for i in b.road_states if i >= 0]
    if road and problem.road is not None:
        x0[road] = problem.heights(0.0)[:len(road)]
    u0 = problem.control(x0, problem.y0[n_x:])[0]
    w0 = problem.inputs(0.0)
    # the analytic Jacobian on both backends (Dirac deltas of a switching law dropped alike): a difference
    # quotient across a switching surface would see a jump as a fast mode
    Jx = b.jacobian(0.0, x0, u0, w0, problem.p)
    Ju = b.input_jacobian(0.0, x0, u0, w0, problem.p)
    Jx = np.nan_to_num(Jx, nan=0.0, posinf=0.0, neginf=0.0)
    Ju = np.nan_to_num(Ju, nan=0.0, posinf=0.0, neginf=0.0)     # a start so large that f overflows
    # the closed loop of closed_loop() (eq 3.52), from the matrices the loop runs: [[A - B Dc M, -B Cc], [Bc M, Ac]]
    M, Dc, Cc = problem.M, problem.Dc, problem.Cc
    A = np.block([[Jx - Ju @ (Dc @ M), -Ju @ Cc], [problem.Bc @ M, problem.Ac]])
    keep = [i for i in range(A.shape[0]) if i not in road]
    return A[np.ix_(keep, keep)]


class FixedStep(Method):
    """A fixed-step explicit method of the generated loop: classical RK4, or Kutta-Merson (the thesis's, section 4.2).

    Every stage evaluates the road, the controller and any switching law
    (a discontinuous damper switches at stage resolution). Options:
    ``record_every`` (record every so many steps, and the last),
    ``max_steps`` (refused before the run if ``t_end / dt`` is more),
    ``blowup`` (a state beyond +-blowup or not finite stops the run; by
    default ``1e6`` times the run's own scale, the largest of 1 and the
    initial states' magnitudes).

    Before the run, the closed loop linearised at the initial state is
    checked against the method's stability region: a step with
    ``|R(lambda dt)| > 1`` for a decaying mode would diverge and return
    numbers that mean nothing, so it is refused, naming the largest stable step.
    """

    options = dict(_LOOP_OPTIONS)

    def __init__(self, name, stages):
        self.name = name
        self.code = METHOD_CODES[name]
        self.stages = stages
        self.half_disk = HALF_DISK.get(name, -1.0)    # -1: every run's eigenvalues computed

    def _loop_matrix(self, problem) -> np.ndarray:
        """The closed loop linearised at the run's start, road heights left out: the matrix whose modes the step must resolve.

        The compiled backend computes it in its generated C (``<model>_loop_matrix``) for a run whose road the C
        evaluates; otherwise :func:`loop_matrix_numpy` does, the same arithmetic in numpy.
        """
        b = problem.model
        if problem.road_kind is not None and "loop_matrix" in getattr(b, "_f", {}):
            return loop_matrix_c(problem)
        return loop_matrix_numpy(problem)

    def spectral_bound(self, problem) -> float:
        """The bound the generated C compares a run's spectral bound with (:data:`HALF_DISK` over the step)."""
        if self.half_disk <= 0:
            return -1.0
        return min(self.half_disk / problem.dt, np.finfo(float).max)    # a subnormal dt: a finite bound still

    def _eigenvalues(self, problem, within=False):
        """The eigenvalues of :meth:`_loop_matrix`: from the generated C for a compiled run, else numpy's.
        ``within``: :data:`WITHIN` instead where the C finds every mode in the method's stable half-disk."""
        if problem.road_kind is not None and "loop_eigenvalues" in getattr(problem.model, "_f", {}):
            lam = loop_eigenvalues_c(problem, self.spectral_bound(problem) if within else -1.0)
            if lam is not None:
                return lam
        A = self._loop_matrix(problem)
        return np.linalg.eigvals(A) if A.size else np.zeros(0, dtype=complex)

    def check_step(self, problem) -> None:
        """Refuse a step outside the stability region of the closed loop linearised at ``x0``.

        Raises
        ------
        ParameterError
            Naming the fastest mode, ``|lambda| dt`` and the largest stable step.
        """
        lam = self._eigenvalues(problem, within=True)
        if lam is WITHIN:                         # every mode in the stable half-disk: nothing to refuse
            return
        h = largest_stable_step(self.name, lam, problem.dt)
        if h < problem.dt:
            fast = lam[np.argmax(np.abs(lam) * (lam.real < 0))]
            raise ParameterError(f"`dt` = {problem.dt:g} s is outside the stability region of {self.name!r} for "
                                 f"the closed loop's mode at {fast:.4g} 1/s (|lambda| dt = {abs(fast) * problem.dt:.3g}): "
                                 f"the run would diverge; the largest stable step is {h:.3g} s")

    def check_steps(self, problems, eigenvalues=None) -> list:
        """:meth:`check_step` of many runs at once: each run's error or ``None``.

        ``eigenvalues``: the runs' loop eigenvalues when the caller has them already (the batch kernel computes
        its lanes' in one C call; an entry ``None`` where that gave up, an exception where that run failed,
        :data:`WITHIN` where every mode is in the stable half-disk; or one complex array, a row per run, when every
        run's was computed), else each is computed here.
        """
        out = [None] * len(problems)
        if isinstance(eigenvalues, np.ndarray):       # a row per run, all computed: one verdict for them all
            if eigenvalues.size:
                self._refuse_unstable(problems, range(len(problems)), eigenvalues, out)
            return out
        lams = {}
        for i, q in enumerate(problems):
            try:
                got = None if eigenvalues is None else eigenvalues[i]
                if isinstance(got, BaseException):
                    raise got
                lam = self._eigenvalues(q, within=True) if got is None else got
                if lam is not WITHIN:             # WITHIN: nothing to refuse
                    lams[i] = lam
            except Exception as exc:              # that run's error alone
                out[i] = exc
        alike = {}                                # one stability verdict for all runs of one size
        for i, lam in lams.items():
            if lam.size:
                alike.setdefault(lam.size, []).append(i)
        for idx in alike.values():
            self._refuse_unstable(problems, idx, np.stack([lams[i] for i in idx]), out)
        return out

    def _refuse_unstable(self, problems, idx, lam, out) -> None:
        """``out[i]``: the refusal of each run ``i`` of ``idx`` whose row of ``lam`` a step would amplify."""
        idx = np.asarray(idx)
        h = np.array([problems[i].dt for i in idx])[:, None]
        for i in idx[np.any(_grows(self.name, lam, h), axis=1)]:
            try:                                  # the one-run check names the mode and the largest stable step
                self.check_step(problems[i])
            except ParameterError as exc:
                out[i] = exc

    def run(self, problem, stop=None):
        self.check_step(problem)
        return problem.model.run_loop(problem, stop)


class AdaptiveKuttaMerson(FixedStep):
    """Kutta-Merson with step control by its embedded error estimate; ``dt`` is the output interval.

    The adaptive steps land on every multiple of ``dt``. Options, beyond
    those of :class:`FixedStep`: ``rtol``, ``atol`` (the error test
    ``|err| <= atol + rtol |y|`` per state, road heights excluded), ``h_min``
    (the smallest step before giving up; ``dt * 1e-9`` by default).
    ``max_steps`` counts accepted and rejected steps.
    """

    dt_meaning = "the output interval, s (the adaptive steps land on its multiples)"
    dt_is_step = False
    options = {**_LOOP_OPTIONS, "rtol": (1e-6, positive_option), "atol": (1e-9, positive_option),
               "h_min": (None, _optional_positive)}

    def __init__(self):
        super().__init__("kutta-merson-adaptive", 5)

    def check_step(self, problem) -> None:
        """Nothing to check: the step control keeps the error, and so the growth, bounded."""
