"""The step check's closed-loop matrix from the generated C, and a batch's runs prepared once per road and controller."""

import dataclasses

import numpy as np
import pytest
import sympy as sp
from _codegen_support import HAVE_COMPILER

import modelgen
from modelgen import Catalogue, Model, ParameterSpec
from modelgen.errors import ParameterError
from modelgen.simulation.lanes import LANES, _loop_eigenvalues, _system
from modelgen.simulation.methods import loop_eigenvalues_c, loop_matrix_c, loop_matrix_numpy, n_loop
from modelgen.simulation.roads import SampledInput, SampledRoad, SlantedBump, Step
from modelgen.simulation.simulate import _Prepared, _problem, simulate_batch

pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")]


@pytest.fixture(scope="module")
def passive():
    return modelgen.load("vehicle7dof", verbose=False)


def _q(model, road, params=None, controller=None, x0=None, dt=1e-3):
    return _problem(model, road, 0.5, dt=dt, method="rk4", controller=controller, params=params, x0=x0, xc0=None,
                    outputs=None, backend=None, options={})


def _same(c_matrix, numpy_matrix):
    assert c_matrix.shape == numpy_matrix.shape
    scale = max(np.max(np.abs(numpy_matrix), initial=0.0), 1e-300)
    assert np.max(np.abs(c_matrix - numpy_matrix), initial=0.0) <= 1e-13 * scale


def _cases(passive):
    from modelgen.thesis.vehicles import vehicle
    v4 = vehicle(4)
    # a road already up at t = 0 (its heights go into the road states before the Jacobian is taken), a start
    # away from rest, and the observer's 14 controller states
    raised = SampledRoad(t=[0.0, 1.0], heights_table=np.array([[0.03, 0.0], [0.01, 0.0], [0.02, 0.0], [0.0, 0.0]]))
    x0 = np.zeros(passive.n_x)
    x0[passive.state_names.index("theta")] = 0.05
    x0[passive.state_names.index("zd")] = 0.3
    return [("passive", _q(passive, SlantedBump(height=0.05))),
            ("raised road, tilted start", _q(passive, raised, x0=x0)),
            ("observer", _q(passive, Step(height=0.02), params=v4.params, controller=v4.controller, dt=5e-4))]


def test_the_c_loop_matrix_is_the_numpy_one(passive):
    for name, q in _cases(passive):
        A = loop_matrix_c(q)
        assert A.shape == (n_loop(q), n_loop(q)), name
        _same(A, loop_matrix_numpy(q))


def test_the_c_loop_matrix_of_switching_and_hydraulic_vehicles(passive):
    from modelgen.symbolic.hydraulics import hydraulic_vehicle
    from modelgen.thesis.hydraulic import MODEL_NAME, widen
    from modelgen.thesis.vehicles import vehicle
    onoff = modelgen.load("vehicle7dof_onoff", verbose=False)
    _same(loop_matrix_c(_q(onoff, SlantedBump(height=0.05))), loop_matrix_numpy(_q(onoff, SlantedBump(height=0.05))))
    model = hydraulic_vehicle()
    cm = modelgen.load(MODEL_NAME, verbose=False)
    c = widen(vehicle(2, "thesis").controller, len(model.states))
    q = _q(cm, SlantedBump(height=0.05), controller=c, x0=model.rest_state())
    A = loop_matrix_c(q)
    _same(A, loop_matrix_numpy(q))
    assert np.any(A[:, -1] != 0)                 # the hydraulic states are in it


def test_a_model_driven_by_its_inputs_directly(tmp_path, monkeypatch):
    """No road states; the disturbance w enters f, and f depends on u nonlinearly: d f/d u by differences."""
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    cat = Catalogue("drive", [ParameterSpec("k", 4.0, "1/s2", "positive", "stiffness"),
                              ParameterSpec("g", 0.5, "1/s", "positive", "gain")])
    x, v, u, w = sp.symbols("x v u w", real=True)
    k, g = cat.symbol("k"), cat.symbol("g")
    model = Model("drive", (x, v), (u,), (w,), [v, -k * sp.sin(x) - g * v * sp.cosh(u) + w], cat)
    m = modelgen.load(model, verbose=False)
    from modelgen.linear.controllers import LinearController
    ctrl = LinearController.state_feedback([[0.7, 0.2]])
    road = SampledInput(t=[0.0, 1.0], values=np.array([[0.4, 0.0]]))
    q = _q(m, road, controller=ctrl, x0=[0.3, -0.2])
    _same(loop_matrix_c(q), loop_matrix_numpy(q))


def _same_spectrum(lam, ref, rtol=1e-10):
    """Two multisets of eigenvalues paired one to one (the assignment of least cost), within rtol of the largest."""
    from scipy.optimize import linear_sum_assignment
    assert lam.shape == ref.shape
    cost = np.abs(lam[:, None] - ref[None, :])
    r, c = linear_sum_assignment(cost)
    assert cost[r, c].max(initial=0.0) <= rtol * max(np.abs(ref).max(initial=0.0), 1.0)


def _eig_c(model, A):
    a = np.array(A, dtype=float, order="C")
    n = a.shape[0]
    wr, wi = np.empty(max(n, 1)), np.empty(max(n, 1))
    ffi = model._ffi
    code = getattr(model._lib, f"{model.name}_eigenvalues")(
        ffi.from_buffer("double[]", a if a.size else np.zeros(1)), n * n, n, ffi.from_buffer("double[]", wr),
        ffi.from_buffer("double[]", wi), n)
    if code == 0:
        assert np.all(np.isfinite(wr[:n])) and np.all(np.isfinite(wi[:n]))
    return code, (wr + 1j * wi)[:n]


def test_the_c_eigenvalues_are_exact_for_a_slightly_changed_matrix(passive):
    """Backward stable: each computed lambda makes A - lambda I singular to rounding (its smallest singular value
    within 1e-12 n of ||A||), even where an eigenvalue is defective and so itself accurate only to sqrt(eps), as
    in the sparse matrices; the trace is their sum; well-conditioned spectra (dense Gaussian, and the same scaled by
    a diagonal similarity over 8 decades, which balancing undoes) are numpy's to 1e-10. Complex pairs come as
    consecutive conjugates."""
    rng = np.random.default_rng(0)
    for trial in range(300):
        n = int(rng.integers(1, 36))
        A = rng.standard_normal((n, n))
        kind = trial % 3
        if kind == 1:
            d = 10.0 ** rng.uniform(-4, 4, n)
            A = d[:, None] * A / d[None, :]
        elif kind == 2:
            A[rng.random((n, n)) < 0.6] = 0.0          # sparse: zero and defective eigenvalues
        code, lam = _eig_c(passive, A)
        assert code == 0, trial
        if kind != 1:
            norm = np.linalg.norm(A, 2)
            for z in lam:
                smallest = np.linalg.svd(A - z * np.eye(n), compute_uv=False)[-1]
                assert smallest <= 1e-12 * n * max(norm, 1e-300), (trial, z)
        assert abs(lam.sum() - np.trace(A)) <= 1e-12 * n * max(np.abs(np.diag(A)).sum(), np.abs(lam).max(), 1.0)
        pairs = lam[lam.imag != 0]
        assert np.array_equal(pairs[0::2], np.conj(pairs[1::2]))
        if kind != 2:
            _same_spectrum(lam, np.linalg.eigvals(A))


def test_the_c_eigenvalues_refuse_what_is_not_finite_and_take_the_trivial_cases(passive):
    assert _eig_c(passive, np.array([[1.0, np.nan], [0.0, 2.0]]))[0] == 1
    assert _eig_c(passive, np.array([[np.inf]]))[0] == 1
    assert _eig_c(passive, np.zeros((0, 0)))[0] == 0
    code, lam = _eig_c(passive, np.array([[-3.5]]))
    assert code == 0 and lam.tolist() == [-3.5]
    code, lam = _eig_c(passive, np.zeros((4, 4)))
    assert code == 0 and np.all(lam == 0)
    code, lam = _eig_c(passive, np.array([[0.0, 1.0], [-4.0, 0.0]]))        # +-2i
    _same_spectrum(lam, np.array([2j, -2j]), rtol=1e-15)


def test_the_c_eigenvalues_of_entries_near_overflow_and_underflow(passive):
    """Scaled by a power of 2 first: entries up to 1e308 neither overflow a sum (balancing looped forever on
    an infinite column norm) nor the 2 x 2 closed form (it gave inf and NaN for a decaying mode), and entries
    near 1e-308 lose nothing to underflow."""
    rng = np.random.default_rng(7)
    gauss = rng.standard_normal((10, 10))
    cases = [np.array([[0.0, 1.0, 0.0], [1e308, 0.0, 0.0], [1e308, 0.0, 1.0]]),
             np.array([[-1e300, 1e300], [1e300, -1e300]]), gauss * 1e200, gauss * 1e300, gauss * 1e-200,
             gauss * 1e-300, np.diag([1e308, -1e-308, 1.0])]
    for A in cases:
        code, lam = _eig_c(passive, A)
        assert code == 0
        _same_spectrum(lam, np.linalg.eigvals(A), rtol=1e-9)


def test_the_c_eigenvalues_refuse_sizes_not_as_stated(passive):
    ffi = passive._ffi
    f = getattr(passive._lib, f"{passive.name}_eigenvalues")
    a, wr, wi = np.eye(3).ravel(), np.full(3, 7.0), np.full(3, 7.0)
    for n_a, n, n_w in ((8, 3, 3), (9, 3, 2), (1, -1, 1), (9, 1 << 21, 3)):
        code = f(ffi.from_buffer("double[]", a), n_a, n, ffi.from_buffer("double[]", wr),
                 ffi.from_buffer("double[]", wi), n_w)
        assert code == 7 and np.all(wr == 7.0) and np.all(wi == 7.0), (n_a, n, n_w)


def test_a_loop_whose_matrix_is_near_overflow_is_refused_not_hung(passive):
    """The observer with Bc scaled until |Bc M| reaches 1e308, all finite: a ParameterError, as before the C
    eigenvalues (whose balancing looped forever on it), in a child process that must end."""
    import subprocess
    import sys
    code = """
import dataclasses, numpy as np, modelgen
from modelgen.errors import ParameterError
from modelgen.simulation.roads import SlantedBump
from modelgen.thesis.vehicles import vehicle
c = vehicle(4).controller
big = dataclasses.replace(c, Bc=c.Bc * (1e308 / np.abs(c.Bc @ c.M).max()))
try:
    modelgen.simulate("vehicle7dof", SlantedBump(height=0.05), 0.01, dt=5e-4, controller=big)
except ParameterError as exc:
    print("refused:", exc)
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "refused:" in done.stdout and "largest stable step" in done.stdout


def test_the_c_loop_eigenvalues_are_the_numpy_ones(passive):
    for name, q in _cases(passive):
        _same_spectrum(loop_eigenvalues_c(q), np.linalg.eigvals(loop_matrix_numpy(q)))


def test_the_half_disks_lie_in_the_stability_regions():
    """Every z with |z| <= HALF_DISK[method] and Re z <= 0 has |R(z)| <= 1 (the maximum of |R| over the half-disk is
    on its boundary: the imaginary segment and the semicircle); and the radius is not far below the largest."""
    from modelgen.simulation.methods import HALF_DISK, stability_function

    def worst(method, r):
        theta = np.linspace(np.pi / 2, 3 * np.pi / 2, 40001)
        z = np.concatenate([r * np.exp(1j * theta), 1j * np.linspace(-r, r, 40001)])
        return np.abs(stability_function(method, z)).max()

    for method, r in HALF_DISK.items():
        assert worst(method, r) <= 1.0 + 1e-14, method
        assert worst(method, 1.1 * r) > 1.0, method        # within 10 % of the largest such radius


@pytest.mark.parametrize("method", ["rk4", "kutta-merson"])
def test_the_spectral_bound_bounds_the_spectrum_and_the_verdicts_are_the_eigenvalues(passive, method):
    """The C skips the eigenvalues only where its bound sqrt(||A^2||_inf) >= rho(A) is within the half-disk, and
    the step check then decides for every step as the eigenvalues alone decide."""
    from modelgen.simulation.methods import HALF_DISK, WITHIN, largest_stable_step
    from modelgen.simulation.simulate import METHODS
    for name, q in _cases(passive):
        q = dataclasses.replace(q, method=METHODS[method])
        assert q.method.spectral_bound(q) == HALF_DISK[method] / q.dt
        A = loop_matrix_numpy(q)
        rho = np.abs(np.linalg.eigvals(A)).max()
        bound = np.sqrt(np.abs(A @ A).sum(axis=1).max())
        assert bound >= rho
        assert loop_eigenvalues_c(q, 0.999 * rho) is not WITHIN, name       # the C's bound is no smaller than rho
        assert loop_eigenvalues_c(q, 1.001 * bound) is WITHIN, name
        assert loop_eigenvalues_c(q, 0.999 * bound) is not WITHIN, name
        assert loop_eigenvalues_c(q, -1.0) is not WITHIN, name
        lam, skipped = np.linalg.eigvals(A), 0
        for dt in np.geomspace(1e-5, 0.05, 25):
            step = dataclasses.replace(q, dt=float(dt))
            skipped += loop_eigenvalues_c(step, q.method.spectral_bound(step)) is WITHIN
            refused = largest_stable_step(method, lam, float(dt)) < dt
            try:
                q.method.check_step(step)
                got = False
            except ParameterError:
                got = True
            assert got == refused, (name, dt)
        assert 0 < skipped < 25, (name, skipped)          # both ways of deciding were taken


def test_a_subnormal_step_or_an_overflowing_loop_is_never_within(passive):
    from modelgen.simulation.methods import WITHIN
    q = _q(passive, SlantedBump(height=0.05))
    tiny = dataclasses.replace(q, dt=1e-310)
    assert np.isfinite(q.method.spectral_bound(tiny))
    p = q.p.copy()
    p[[passive.parameter_names.index(n) for n in ("c_f", "c_r")]] = 1e300     # (c / m)^2 overflows in A^2
    huge = dataclasses.replace(q, p=p)
    A = loop_matrix_c(huge)                                        # the C's own (no parameter check there)
    assert np.isfinite(A).all()
    with np.errstate(over="ignore", invalid="ignore"):
        assert not np.isfinite(np.abs(A @ A).sum(axis=1)).all()
    assert loop_eigenvalues_c(huge, np.inf) is not WITHIN        # rows that overflow: the eigenvalues' way
    assert loop_eigenvalues_c(q, np.inf) is WITHIN


def test_a_block_of_runs_within_and_not_refuses_the_stiff_ones_by_their_eigenvalues(passive):
    from modelgen.simulation.methods import WITHIN
    base = passive.parameter_vector()
    stiff = base.copy()
    stiff[passive.parameter_names.index("k_t")] *= 2000.0
    problems = [_q(passive, SlantedBump(height=0.05), params=p, dt=2e-3) for p in (base, stiff, base * 1.01, stiff)]
    keep = []
    lams = _loop_eigenvalues(problems, *_system(problems, None, keep))
    assert [lam is WITHIN for lam in lams] == [True, False, True, False]
    verdicts = problems[0].method.check_steps(problems, lams)
    assert verdicts[0] is None and verdicts[2] is None
    for v in (verdicts[1], verdicts[3]):
        assert isinstance(v, ParameterError) and "largest stable step" in str(v) and "mode at" in str(v)


def test_a_batch_of_a_slow_loop_skips_the_eigenvalues_and_runs(passive):
    from modelgen.simulation.methods import WITHIN
    problems = [_q(passive, SlantedBump(height=h)) for h in (0.03, 0.04, 0.05)]
    keep = []
    sys_, y0, n_blocks = _system(problems, None, keep)
    lams = _loop_eigenvalues(problems, sys_, y0, n_blocks)
    assert all(lam is WITHIN for lam in lams)
    assert problems[0].method.check_steps(problems, lams) == [None] * 3
    results = simulate_batch(passive, SlantedBump(height=0.05), 0.1, dt=1e-3,
                             params=[passive.parameter_vector() * f for f in (1.0, 1.01, 1.02)], workers=1)
    assert len(results) == 3 and all(r.t[-1] == pytest.approx(0.1) for r in results)


def test_the_lanes_eigenvalues_are_each_runs(passive):
    from modelgen.thesis.vehicles import vehicle
    v4 = vehicle(4)
    rng = np.random.default_rng(3)
    controllers = [dataclasses.replace(v4.controller, Cc=v4.controller.Cc * f) for f in rng.uniform(0.8, 1.2, 13)]
    problems = [_q(passive, SlantedBump(height=h), params=v4.params, controller=c, dt=5e-4)
                for h, c in zip(rng.uniform(0.02, 0.08, 13), controllers)]
    keep = []
    sys_, y0, n_blocks = _system(problems, None, keep)     # two blocks: 8 runs and 5
    assert n_blocks == 2
    lams = _loop_eigenvalues(problems, sys_, y0, n_blocks)
    assert len(lams) == 13
    for lam, q in zip(lams, problems):
        assert lam.shape == (n_loop(q),)
        _same_spectrum(lam, np.linalg.eigvals(loop_matrix_numpy(q)))
    assert not np.allclose(np.sort_complex(lams[0]), np.sort_complex(lams[1]))   # each lane its own controller
    assert not np.allclose(np.sort_complex(lams[8]), np.sort_complex(lams[0]))   # and each block its own


def test_the_c_refuses_matrix_sizes_it_was_not_given_and_writes_nothing(passive):
    q = _q(passive, SlantedBump(height=0.05))
    keep = []
    sys_ = passive._system(q, keep)
    n = n_loop(q)
    ffi, f = passive._ffi, passive._f
    for n_y0, n_A in ((q.y0.size, n * n - 1), (q.y0.size + 1, n * n), (q.y0.size - 1, n * n)):
        A = np.full(n * n + 4, 7.0)
        y0 = np.zeros(q.y0.size + 1)
        code = f["loop_matrix"](sys_, ffi.from_buffer("double[]", y0), n_y0, ffi.from_buffer("double[]", A), n_A)
        assert code == 7 and np.all(A == 7.0), (n_y0, n_A)
    for n_y0, size in ((q.y0.size + 1, n), (q.y0.size, n + 1)):
        lanes, y0, _ = _system([q] * 3, None, keep)
        re, im = np.full(3 * (n + 1), 7.0), np.full(3 * (n + 1), 7.0)
        codes = np.zeros(LANES, dtype=np.int32)
        code = f["loop_eigenvalues_lanes"](lanes, y0, n_y0, ffi.from_buffer("double[]", re),
                                           ffi.from_buffer("double[]", im), size, -1.0,
                                           ffi.from_buffer("int32_t[]", codes))
        assert (code == 7 and np.all(re == 7.0) and np.all(im == 7.0)) or (code == 0 and np.all(codes[:3] == 7)
                                                                            and np.all(re == 7.0)), (n_y0, size)


def test_an_unstable_step_is_refused_with_the_c_matrix_as_with_numpys(passive):
    """The refusal's message names the largest stable step of numpy's eigenvalues of the numpy matrix."""
    import re
    from modelgen.simulation.methods import largest_stable_step
    from modelgen.thesis.vehicles import vehicle
    c = vehicle(4).controller
    q = _q(passive, SlantedBump(height=0.05), controller=c, dt=0.002)
    expected = largest_stable_step("rk4", np.linalg.eigvals(loop_matrix_numpy(q)), 0.002)
    assert expected < 0.002
    with pytest.raises(ParameterError, match=re.escape(f"largest stable step is {expected:.3g} s")):
        modelgen.simulate(passive, SlantedBump(height=0.05), 0.024, dt=0.002, controller=c)
    lam_c = np.sort_complex(np.linalg.eigvals(loop_matrix_c(q)))
    lam_numpy = np.sort_complex(np.linalg.eigvals(loop_matrix_numpy(q)))
    assert np.allclose(lam_c, lam_numpy, rtol=1e-9)


# --- a batch's runs prepared once per road and controller ---------------------------------------------

def _fields(q):
    return {f.name: getattr(q, f.name) for f in dataclasses.fields(q)}


def test_prepared_runs_are_the_problems_prepare_makes(passive):
    road, other = SlantedBump(height=0.05), Step(height=0.02)
    prepared = _Prepared(passive, 0.5, dt=1e-3, method="rk4", outputs=("F_a", "z_a"), options={"record_every": 2})
    rng = np.random.default_rng(0)
    for r in (road, road, other, road, other):
        p = {"k_f": float(rng.uniform(15000, 25000)), "c_r": float(rng.uniform(1000, 2000))}
        got = prepared.problem(p, None, r, None, None)
        ref = _problem(passive, r, 0.5, dt=1e-3, method="rk4", controller=None, params=p, x0=None, xc0=None,
                       outputs=("F_a", "z_a"), backend=None, options={"record_every": 2})
        a, b = _fields(got), _fields(ref)
        assert a.keys() == b.keys()
        for name in a:
            if isinstance(a[name], np.ndarray):
                assert np.array_equal(a[name], b[name]) and not a[name].flags.writeable, name
            elif name not in ("model", "method"):
                assert a[name] == b[name], name
    assert len(prepared._made) == 2               # one preparation per road


def test_a_problem_copied_with_new_parameters_has_nothing_to_recompute():
    """``Problem.with_vector`` copies the fields: a ``__post_init__`` or a cached property would go stale."""
    from functools import cached_property
    from modelgen.simulation.problem import Problem
    assert not hasattr(Problem, "__post_init__")
    assert not any(isinstance(v, cached_property) for v in vars(Problem).values())


def test_a_batch_s_runs_take_their_rows_of_its_read_only_table_and_nothing_writable(passive):
    """A batch's runs keep the rows of its checked table as they are (no copy), and nothing a caller can write."""
    from modelgen.simulation.simulate import _checked_table
    params = [passive.parameter_vector() * s for s in (1.0, 1.01, 1.02)]
    rows = _checked_table(passive, params)
    q = _problem(passive, SlantedBump(height=0.05), 0.1, dt=1e-3, method="rk4", controller=None, params=None,
                 x0=None, xc0=None, outputs=None, backend=None, options={})
    got = q.with_vector(rows[1], copy=False)
    assert got.p is rows[1] and not got.p.flags.writeable and np.array_equal(got.p, params[1])
    params[1][0] = 123.0                          # the caller's vector is not the run's
    assert got.p[0] != 123.0
    with pytest.raises(ValueError, match="read-only"):
        q.with_vector(params[1], copy=False)      # a vector the caller still holds is copied, or refused
    view = params[2].view()
    view.setflags(write=False)
    with pytest.raises(ValueError, match="no writable array shares"):
        q.with_vector(view, copy=False)           # read-only, but the caller can write its base


def test_prepared_runs_share_a_controller_and_a_start_and_design_each_their_own(passive):
    from modelgen.linear.controllers import ControllerDesign, LinearController
    from modelgen.thesis.vehicles import vehicle
    road, c = SlantedBump(height=0.05), vehicle(4).controller
    x0 = np.zeros(passive.n_x)
    x0[passive.state_names.index("zd")] = 0.2
    prepared = _Prepared(passive, 0.5, dt=5e-4, method="rk4", outputs=None, options={})
    for k_f in (18000.0, 21000.0, 24000.0):
        got = prepared.problem({"k_f": k_f}, c, road, x0, None)
        ref = _problem(passive, road, 0.5, dt=5e-4, method="rk4", controller=c, params={"k_f": k_f}, x0=x0,
                       xc0=None, outputs=None, backend=None, options={})
        for name in ("p", "y0", "M", "Dc", "Ac", "Bc", "Cc", "road_params", "out_index"):
            assert np.array_equal(getattr(got, name), getattr(ref, name)), name
        assert got.controller is c and got.controller_states == ref.controller_states
    assert len(prepared._made) == 1
    design = ControllerDesign(lambda ps: LinearController.state_feedback(np.full((passive.n_u, passive.n_x),
                                                                                 1e-4 * ps["k_f"])),
                              passive.catalogue)
    runs = [prepared.problem({"k_f": k}, design, road, None, None) for k in (18000.0, 24000.0)]
    assert runs[0].Dc[0, 0] == pytest.approx(1.8) and runs[1].Dc[0, 0] == pytest.approx(2.4)
    assert len(prepared._made) == 1               # a design is prepared for each run, never shared


def test_the_lanes_eigenvalues_refuse_a_road_longer_than_its_kind_before_reading_it(passive):
    q = _q(passive, SlantedBump(height=0.05))
    n = n_loop(q)
    ffi, f = passive._ffi, passive._f
    keep = []
    lanes, y0, _ = _system([q] * 3, None, keep)
    lanes[0].n_road = 7                               # a bump has 6: the 7th entry of the last lane is past the array
    re, im = np.full(3 * n, 7.0), np.full(3 * n, 7.0)
    codes = np.zeros(LANES, dtype=np.int32)
    code = f["loop_eigenvalues_lanes"](lanes, y0, q.y0.size, ffi.from_buffer("double[]", re),
                                       ffi.from_buffer("double[]", im), n, -1.0, ffi.from_buffer("int32_t[]", codes))
    assert code == 7 and np.all(re == 7.0) and np.all(codes == 0)


def test_a_batch_refuses_a_later_runs_parameters_as_a_single_run_would(passive):
    params = [None, {"k_f": 18000.0}, {"k_f": -1.0}]
    with pytest.raises(ParameterError) as batch:
        simulate_batch(passive, SlantedBump(height=0.05), 0.2, dt=1e-3, params=params)
    with pytest.raises(ParameterError) as single:
        modelgen.simulate(passive, SlantedBump(height=0.05), 0.2, dt=1e-3, params={"k_f": -1.0})
    assert str(batch.value) == str(single.value)


def test_a_batch_of_shared_roads_gives_what_separate_runs_give(passive):
    road = SlantedBump(height=0.05, lr_delay=0.02)
    params = [{"k_f": k} for k in np.linspace(15000, 25000, LANES + 2)]
    batch = simulate_batch(passive, road, 0.3, dt=1e-3, params=params, outputs=["F_a"])
    for p, r in zip(params, batch):
        alone = modelgen.simulate(passive, road, 0.3, dt=1e-3, params=p, outputs=["F_a"])
        assert np.allclose(r["F_a"], alone["F_a"], rtol=1e-12, atol=1e-12 * np.abs(alone["F_a"]).max())
