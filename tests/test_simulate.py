"""Simulation: compiled loop vs numpy, Jacobians, road evaluation, switching dampers, blow-ups, bad input, batches."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from _codegen_support import needs_compiler
from _numerics import central_jacobian
from modelgen.linear.controllers import LinearController
from modelgen.errors import ParameterError, ShapeError, SimulationError
from modelgen.simulation.roads import SampledRoad, SlantedBump, Step
from modelgen.symbolic.semiactive import onoff_vehicle
from modelgen.simulation import METHODS, load, numpy_model, simulate, simulate_batch, summary
from modelgen.simulation.problem import prepare
from modelgen.symbolic.vehicle7dof import vehicle7dof

pytestmark = []
BUMP = SlantedBump(height=0.05, lr_delay=0.02)
STEP = Step(height=0.05)


def _matrix(result):
    return np.column_stack(list(result.states.values()))


def _assert_same_trajectory(a, b, rtol=1e-9):
    """Every state agrees to ``rtol`` relative to its own peak magnitude (and the outputs likewise)."""
    assert a.t.shape == b.t.shape
    np.testing.assert_array_equal(a.t, b.t)
    ya, yb = _matrix(a), _matrix(b)
    scale = np.abs(yb).max(axis=0)
    assert np.all(np.abs(ya - yb) <= rtol * scale + 1e-300), np.max(np.abs(ya - yb) / np.maximum(scale, 1e-300))
    for name in b.outputs:
        s = np.abs(b.outputs[name]).max()
        assert np.all(np.abs(a.outputs[name] - b.outputs[name]) <= rtol * s + 1e-300), name


def random_controller(nx=18, ny=8, nc=6, seed=0):
    rng = np.random.default_rng(seed)
    return LinearController(M=rng.normal(size=(ny, nx)), Dc=50 * rng.normal(size=(4, ny)),
                            Ac=-20 * np.eye(nc) + rng.normal(size=(nc, nc)), Bc=rng.normal(size=(nc, ny)),
                            Cc=100 * rng.normal(size=(4, nc)))


@pytest.fixture(scope="module")
def v7():
    return load("vehicle7dof", verbose=False), numpy_model(vehicle7dof())


@pytest.fixture(scope="module")
def onoff():
    return load("vehicle7dof_onoff", verbose=False), numpy_model(onoff_vehicle())


# Compiled vs numpy ---------------------------------------------------------------

@needs_compiler
@pytest.mark.parametrize("method", ["rk4", "kutta-merson", "kutta-merson-adaptive"])
def test_compiled_equals_numpy_passive_bump(v7, method):
    cm, nm = v7
    a = simulate(cm, BUMP, 0.6, dt=0.002, method=method)
    b = simulate(nm, BUMP, 0.6, dt=0.002, method=method)
    _assert_same_trajectory(a, b)
    assert a.stats.nfev == b.stats.nfev and a.stats.steps == b.stats.steps
    assert np.abs(a["z"]).max() > 1e-3


@needs_compiler
def test_compiled_equals_numpy_with_a_dynamic_controller(v7):
    cm, nm = v7
    ctrl = random_controller()
    params = {"k_f": 15000.0, "M_s": 900.0}
    a = simulate(cm, STEP, 0.4, dt=0.001, method="kutta-merson", controller=ctrl, params=params)
    b = simulate(nm, STEP, 0.4, dt=0.001, method="kutta-merson", controller=ctrl, params=params)
    _assert_same_trajectory(a, b)
    assert "xc1" in a.states and np.abs(a["xc6"]).max() > 0
    # the controller law is what the result says: u = -(Cc xc + Dc M x)
    x = _matrix(a)[:, :18]
    xc = _matrix(a)[:, 18:]
    u = -(xc @ ctrl.Cc.T + (x @ ctrl.M.T) @ ctrl.Dc.T)
    np.testing.assert_allclose(np.column_stack([a[f"F_{i}"] for i in range(1, 5)]), u, rtol=1e-12, atol=1e-9)


@needs_compiler
def test_compiled_equals_numpy_onoff_and_sampled_road(onoff):
    cm, nm = onoff
    t = np.linspace(0, 0.5, 37)
    rng = np.random.default_rng(3)
    road = SampledRoad(t, 0.02 * rng.standard_normal((4, t.size)))
    a = simulate(cm, road, 0.5, dt=0.001, method="rk4")
    b = simulate(nm, road, 0.5, dt=0.001, method="rk4")
    _assert_same_trajectory(a, b)
    damp = a["F_damp_a"] / np.where(a["defl_rate_a"] == 0, 1, -a["defl_rate_a"])
    assert np.any(np.isclose(damp, 348.0)) and np.any(np.isclose(damp, 35.0))   # both branches taken


def test_numpy_backend_differs_when_parameters_do(v7):
    """A guard on the comparisons above: a changed parameter is seen."""
    _, nm = v7
    a = simulate(nm, BUMP, 0.1, dt=0.002)
    b = simulate(nm, BUMP, 0.1, dt=0.002, params={"k_f": 13000.0})
    assert np.abs(a["z"] - b["z"]).max() > 1e-9


# Jacobian ---------------------------------------------------------------------------

@needs_compiler
@pytest.mark.parametrize("which", ["v7", "onoff"])
def test_jacobian_equals_central_differences(which, request):
    cm, _ = request.getfixturevalue(which)
    rng = np.random.default_rng(11)
    checked = 0
    while checked < 8:
        x = rng.normal(scale=[0.5, 0.5, 0.1, 0.1, 0.05, 0.5] + [0.05, 0.5] * 4 + [0.05] * 4)
        u, w = rng.normal(scale=500, size=4), rng.normal(scale=0.5, size=4)
        p = cm.defaults * rng.uniform(0.8, 1.25, size=cm.n_p)
        out = cm.outputs(0.0, x, u, w, p)
        # stay away from the switching surfaces of the on/off damper, where df/dx does not exist
        if which == "onoff" and min(abs(out[f"defl_rate_{c}"] * out[f"zd_{c}"]) for c in "abcd") < 1e-3:
            continue
        h = 1e-6 * np.maximum(np.abs(x), 1e-2)
        fd = central_jacobian(lambda xx: cm.rhs(0.0, xx, u, w, p), x, h)
        jac = cm.jacobian(0.0, x, u, w, p)
        scale = np.abs(jac).max(axis=1, keepdims=True) + 1e-12
        assert np.max(np.abs(jac - fd) / scale) < 1e-6
        checked += 1


@needs_compiler
def test_jacobian_at_equilibrium_is_A_tilde(v7):
    cm, _ = v7
    v = vehicle7dof()
    A_tilde = v.tracking[0]
    np.testing.assert_allclose(cm.jacobian(0.0, np.zeros(18)), A_tilde.numeric(), rtol=1e-13, atol=1e-12)
    params = v.catalogue.defaults().replace(k_f=14000.0, c_r=900.0, a=1.0, M_3=160.0)
    np.testing.assert_allclose(cm.jacobian(0.0, np.zeros(18), params=params), A_tilde.numeric(params),
                               rtol=1e-13, atol=1e-12)


# The road is evaluated, not integrated -------------------------------------------------

@needs_compiler
def test_road_heights_are_evaluated_exactly(v7):
    cm, _ = v7
    res = simulate(cm, BUMP, 1.0, dt=0.002, method="rk4")
    heights = BUMP.heights(res.t)
    for j, name in enumerate(("z_lf", "z_lr", "z_rf", "z_rr")):
        np.testing.assert_allclose(res[name], heights[j], rtol=1e-15, atol=1e-17)
    after = res.t > BUMP.arrival.max() + BUMP.duration
    assert np.all(res["z_rr"][after] == 0.0)


@needs_compiler
def test_sampled_road_interpolates_like_numpy(v7):
    cm, _ = v7
    t = np.array([0.0, 0.1, 0.25, 0.3])
    road = SampledRoad(t, np.array([[0, 0.02, 0.01, 0.0], [0, 0, 0.03, 0.03], [0.01, 0, 0, 0], [0, 0, 0, 0.05]]))
    res = simulate(cm, road, 0.4, dt=0.001, outputs=())
    np.testing.assert_allclose(np.vstack([res[n] for n in ("z_lf", "z_lr", "z_rf", "z_rr")]), road.heights(res.t),
                               rtol=1e-14, atol=1e-16)


# Integrators ------------------------------------------------------------------------------

@needs_compiler
@pytest.mark.parametrize("method", ["rk4", "kutta-merson"])
def test_fourth_order_convergence_on_a_smooth_problem(v7, method):
    cm, _ = v7
    flat = SlantedBump(height=0.01, start=10.0)            # never reached: a free response
    x0 = np.zeros(18)
    x0[[0, 1, 5, 7]] = [0.3, 0.2, 0.5, 1.0]
    ends = [simulate(cm, flat, 0.5, dt=h, method=method, x0=x0, outputs=())["z"][-1] for h in (4e-3, 2e-3, 1e-3)]
    ratio = abs(ends[0] - ends[1]) / abs(ends[1] - ends[2])
    assert 12 < ratio < 20            # 2**4 = 16 for a fourth-order method


@needs_compiler
def test_adaptive_kutta_merson_meets_its_tolerance(v7):
    cm, _ = v7
    # the bump's kinks limit the fixed step's accuracy, so the reference is very fine
    fine = simulate(cm, BUMP, 1.0, dt=0.000025, method="rk4", outputs=(), record_every=80)
    errors = []
    for tol in (1e-6, 1e-8):
        adaptive = simulate(cm, BUMP, 1.0, dt=0.002, method="kutta-merson-adaptive", rtol=tol, atol=tol * 1e-3,
                               outputs=())
        errors.append(np.abs(adaptive["z"] - fine["z"]).max() / np.abs(fine["z"]).max())
        assert adaptive.stats.rejected > 0 and adaptive.stats.steps > 500
    assert errors[0] < 1e-5 and errors[1] < 1e-6 and errors[1] < errors[0] / 3


@needs_compiler
def test_onoff_switching_against_step_halving(onoff):
    """The switching law evaluated at every stage of a fixed step, measured against step halving.

    Stated tolerance: peak bounce, pitch and corner force at 1 ms agree with
    0.5 ms to 3 %, and 0.5 ms with 0.25 ms likewise; the peak roll on the
    slanted bump, the most sensitive figure, to 10 % and 5 %. (Measured:
    bounce and pitch about 1 %, roll 7.8 % at 1 ms and 0.8 % at 0.5 ms; at the
    thesis's 2 ms the roll peak is about 10 % low. Switching makes the
    scheme converge irregularly, near first order, not fourth: see
    benchmarks/README.md.)
    """
    cm, _ = onoff
    for road in (BUMP, STEP):
        peaks = {}
        for dt in (0.001, 0.0005, 0.00025):
            res = simulate(cm, road, 3.0, dt=dt, method="rk4", outputs=("F_a",))
            peaks[dt] = np.array([np.abs(res[n]).max() for n in ("z", "theta", "phi", "F_a")])
        for (coarse, fine), roll_tol in zip(((0.001, 0.0005), (0.0005, 0.00025)), (0.10, 0.05)):
            tol = np.array([0.03, 0.03, roll_tol, 0.03])
            assert np.all(np.abs(peaks[coarse] - peaks[fine]) <= tol * peaks[fine]), (road, coarse)


# Blow-ups ------------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", [pytest.param("c", marks=[pytest.mark.compiler]), "numpy"])
def test_unstable_gain_stops_with_time_and_state(backend):
    from _codegen_support import HAVE_COMPILER
    if backend == "c" and not HAVE_COMPILER:
        pytest.skip("no C compiler found (install gcc; CI has one)")
    K = np.zeros((4, 18))
    K[:, 4] = -2e5                                 # push the body further the higher it is
    x0 = np.zeros(18)
    x0[4] = 0.01
    with pytest.raises(SimulationError, match=r"t = [0-9.]+ s: state '\w+'"):
        simulate("vehicle7dof", BUMP, 5.0, dt=0.002, backend=backend, controller=LinearController.state_feedback(K),
                 x0=x0)


@needs_compiler
def test_step_too_large_for_the_wheel_hop_is_refused_and_a_blow_up_stops(v7):
    cm, _ = v7
    with pytest.raises(ParameterError, match="outside the stability region of 'rk4'"):
        simulate(cm, STEP, 5.0, dt=0.06, method="rk4")
    with pytest.raises(SimulationError, match="blew up at t ="):          # a limit the state does exceed
        simulate(cm, STEP, 0.5, dt=0.001, method="rk4", blowup=1e-3)


# Bad input ---------------------------------------------------------------------------------------

@needs_compiler
@pytest.mark.parametrize("kwargs, error, match", [
    ({"dt": 0.0}, ParameterError, "`dt` must be positive"),
    ({"dt": -1e-3}, ParameterError, "`dt` must be positive"),
    ({"t_end": 0.0}, ParameterError, "`t_end` must be positive"),
    ({"t_end": float("nan")}, ParameterError, "`t_end` must be finite"),
    ({"x0": np.zeros(17)}, ShapeError, r"`x0`: expected shape \(18,\)"),
    ({"x0": np.zeros(18, dtype=complex)}, ShapeError, "`x0` must be a real numeric array"),
    ({"x0": np.full(18, np.inf)}, ParameterError, "`x0` must be finite"),
    ({"xc0": [0.1]}, ShapeError, r"`xc0` is the controller's initial state, but no controller was given"),
    ({"xc0": [0.1], "controller": LinearController.state_feedback(np.zeros((4, 18)))}, ShapeError,
     r"this controller has no states \(a static gain\): leave it out \(got 1 values\)"),
    ({"params": np.zeros(24)}, ShapeError, r"`params`: expected shape \(25,\)"),
    ({"params": {"k_f": float("nan")}}, ParameterError, "must be finite"),
    ({"params": {"k_q": 1.0}}, ParameterError, "unknown parameters"),
    ({"method": "euler"}, ParameterError, "unknown `method`"),
    ({"outputs": ["F_x"]}, ParameterError, "unknown outputs"),
    ({"record_every": 0}, ParameterError, "`record_every`"),
    ({"controller": LinearController.state_feedback(np.zeros((4, 17)))}, ShapeError, r"controller.M"),
    ({"road": Step(height=0.05, rise=0.01)}, ParameterError, "less than the step"),
])
def test_bad_input_is_refused_before_anything_runs(v7, kwargs, error, match):
    cm, _ = v7
    args = {"road": BUMP, "t_end": 1.0, "dt": 0.001}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        simulate(cm, args.pop("road"), args.pop("t_end"), **args)


def test_unknown_keywords_are_refused():
    with pytest.raises(ParameterError, match="does not take 'stepsize'"):
        simulate("vehicle7dof", BUMP, 1.0, dt=0.001, backend="numpy", stepsize=0.1)


@needs_compiler
def test_non_increasing_sampled_road_is_refused(v7):
    cm, _ = v7
    with pytest.raises(ParameterError, match="strictly increasing"):
        SampledRoad(np.array([0.0, 0.2, 0.1]), np.zeros((4, 3)))
    road = SampledRoad(np.array([0.0, 0.1, 0.2]), np.zeros((4, 3)))
    object.__setattr__(road, "t", np.array([0.0, 0.2, 0.2]))     # bypass the constructor's check
    with pytest.raises(ParameterError, match="strictly increasing"):
        simulate(cm, road, 1.0, dt=0.001)


@needs_compiler
def test_c_refuses_arrays_smaller_than_it_needs(v7):
    """Defence in depth: called directly with too few rows, the C loop writes nothing and says so."""
    cm, _ = v7
    ffi, lib = cm._ffi, cm._lib
    job = prepare(cm, METHODS["rk4"], BUMP, 0.1, dt=0.001, outputs=("F_a",))
    keep = []
    sys_ = cm._system(job, keep)
    opt = ffi.new("vehicle7dof_options *")
    opt.method, opt.t_end, opt.dt, opt.n_steps, opt.record_every = 0, 0.1, 0.001, job.n_steps, 1
    opt.rtol, opt.atol, opt.h_min, opt.max_steps, opt.blowup = 1e-6, 1e-9, 1e-12, 1000, 1e6
    opt.n_y0 = job.y0.size
    rows = job.n_records - 1                       # one row short
    t = np.full(rows + 1, 7.0)                     # a sentinel beyond the declared size
    y, u, out = np.zeros((rows, 18)), np.zeros((rows, 4)), np.zeros((rows, 1))
    rec = ffi.new("vehicle7dof_record *")
    rec.n_rec, rec.n_out, rec.n_y, rec.n_u = rows, 1, 18, 4
    rec.t, rec.y, rec.u, rec.out = (ffi.from_buffer("double[]", a) for a in (t, y, u, out))
    index = np.array([0], dtype=np.int64)
    rec.out_index = ffi.from_buffer("int64_t[]", index)
    st = ffi.new("vehicle7dof_status *")
    y0 = ffi.from_buffer("double[]", job.y0, require_writable=False)
    assert lib.vehicle7dof_simulate(sys_, opt, y0, rec, st) == lib.VEHICLE7DOF_BAD_SIZE
    assert np.all(t == 7.0)
    index[0] = 10_000                              # an output index out of range
    rec.n_rec = job.n_records
    t2 = np.empty(job.n_records)
    rec.t = ffi.from_buffer("double[]", t2)
    assert lib.vehicle7dof_simulate(sys_, opt, y0, rec, st) == lib.VEHICLE7DOF_BAD_SIZE
    index[0] = 0
    opt.dt = -1.0                                  # a value, not a size, that is wrong
    assert lib.vehicle7dof_simulate(sys_, opt, y0, rec, st) == lib.VEHICLE7DOF_BAD_INPUT


@needs_compiler
def test_point_functions_check_sizes(v7):
    cm, _ = v7
    with pytest.raises(ShapeError, match=r"`x`: expected shape \(18,\)"):
        cm.rhs(0.0, np.zeros(20))
    with pytest.raises(ShapeError, match=r"`u`: expected shape \(4,\)"):
        cm.jacobian(0.0, np.zeros(18), u=np.zeros(3))
    g = cm.system_rhs(prepare(cm, METHODS["rk4"], BUMP, 1.0, dt=0.001, outputs=()))
    with pytest.raises(ShapeError):
        g(0.0, np.zeros(5))


# Batches ---------------------------------------------------------------------------------------------

@needs_compiler
def test_batch_equals_single_runs(v7):
    cm, _ = v7
    rng = np.random.default_rng(5)
    P = cm.defaults * rng.uniform(0.9, 1.1, size=(6, cm.n_p))
    roads = [BUMP, STEP] * 3
    scalar = simulate_batch(cm, roads, 0.5, dt=0.002, params=P, outputs=("F_a",), vectorise=False)
    batch = simulate_batch(cm, roads, 0.5, dt=0.002, params=P, outputs=("F_a",))
    for p, road, res, res_scalar in zip(P, roads, batch, scalar):
        single = simulate(cm, road, 0.5, dt=0.002, params=p, outputs=("F_a",))
        np.testing.assert_array_equal(_matrix(res_scalar), _matrix(single))      # the scalar loop, bit for bit
        # the batch kernel: the same operations and the same sine and cosine (tests/test_lanes.py)
        np.testing.assert_array_equal(_matrix(res), _matrix(single))
    gains = [LinearController.state_feedback(np.full((4, 18), g)) for g in (0.0, 100.0, 200.0)]
    reduced = simulate_batch(cm, BUMP, 0.5, dt=0.002, controllers=gains, reduce=summary(["z", "F_a"]))
    assert [r["peak"]["z"] for r in reduced] == pytest.approx([
        np.abs(simulate(cm, BUMP, 0.5, dt=0.002, controller=c)["z"]).max() for c in gains], rel=1e-12)
    assert reduced[0]["integral_sq"]["F_a"] > 0


@needs_compiler
def test_a_batch_s_reduce_runs_in_the_calling_thread_once_a_run_and_its_error_is_the_batch_s(v7):
    import threading
    cm, _ = v7
    P = cm.defaults * np.random.default_rng(6).uniform(0.9, 1.1, size=(40, cm.n_p))
    seen = []

    def peak(result):
        seen.append(threading.current_thread())
        return float(np.abs(result["F_a"]).max())

    got = simulate_batch(cm, BUMP, 0.3, dt=0.002, params=P, outputs=("F_a",), reduce=peak, workers=2)
    assert seen == [threading.current_thread()] * 40
    whole = simulate_batch(cm, BUMP, 0.3, dt=0.002, params=P, outputs=("F_a",), workers=2)
    assert got == [float(np.abs(r["F_a"]).max()) for r in whole]

    def fails_on_big(result):
        if np.abs(result["F_a"]).max() > np.median(got):
            raise ArithmeticError("a metric failed")
        return 0.0

    with pytest.raises(ArithmeticError, match="a metric failed"):
        simulate_batch(cm, BUMP, 0.3, dt=0.002, params=P, outputs=("F_a",), reduce=fails_on_big, workers=2)


@needs_compiler
@pytest.mark.parametrize("name, method", [("vehicle7dof", "rk4"), ("vehicle7dof_onoff", "kutta-merson"),
                                          ("vehicle7dof_hydraulic", "rk4")])
@pytest.mark.parametrize("vectorise", [False, True])
def test_the_trajectory_does_not_depend_on_what_is_recorded(name, method, vectorise):
    """A recorded step computes its outputs with the next step's first stage; the states are the same bits
    whichever steps are recorded and whether any output is."""
    cm = load(name, verbose=False)
    P = cm.defaults * np.random.default_rng(8).uniform(0.9, 1.1, size=(8, cm.n_p))
    kw = dict(dt=1e-3, params=P, method=method, vectorise=vectorise)
    if "hydraulic" in name:                 # from rest: the chambers' pressures of the default valves
        from modelgen.symbolic.hydraulics import hydraulic_vehicle
        model = hydraulic_vehicle()
        P[:, list(cm.parameter_names).index("p_s"):] = cm.defaults[list(cm.parameter_names).index("p_s"):]
        kw.update(dt=2e-4, x0=model.rest_state(model._checked(None)))
    some = list(cm.output_names)[::-3]                  # a subset, in another order
    every = simulate_batch(cm, BUMP, 0.6, outputs=list(cm.output_names), **kw)
    sparse = simulate_batch(cm, BUMP, 0.6, outputs=some, record_every=7, **kw)     # 7 does not divide the steps
    bare = simulate_batch(cm, BUMP, 0.6, outputs=(), record_every=7, **kw)
    assert [r.info.get("lanes") for r in every + sparse + bare] == [8 if vectorise else None] * 24
    for a, b, c in zip(every, sparse, bare):
        assert b.t.tobytes() == c.t.tobytes() and np.array_equal(b.t[:-1], a.t[:-1:7]) and b.t[-1] == a.t[-1]
        assert list(b.outputs)[:len(some)] == some        # as asked (the control inputs after them)
        for table, mine in (("states", c.states), ("outputs", None)):
            for key, v in getattr(b, table).items():
                full = getattr(a, table)[key]
                assert np.concatenate([full[:-1:7], full[-1:]]).tobytes() == v.tobytes(), (table, key)
                if mine is not None:
                    assert mine[key].tobytes() == v.tobytes(), key


@needs_compiler
def test_batch_validates_every_run_first(v7):
    cm, _ = v7
    P = np.tile(cm.defaults, (3, 1))
    P[2, 0] = np.nan
    with pytest.raises(ParameterError, match="finite"):
        simulate_batch(cm, BUMP, 0.5, dt=0.002, params=P)
    with pytest.raises(ShapeError, match="batch of 3"):
        simulate_batch(cm, [BUMP, STEP], 0.5, dt=0.002, params=np.tile(cm.defaults, (3, 1)))


@needs_compiler
def test_modelgen_load_and_simulate_entry_points():
    import modelgen
    m = modelgen.load("vehicle7dof", verbose=False)
    res = simulate(m, BUMP, 0.2, dt=0.002, method="kutta-merson")
    assert res.stats.backend == "c" and res.stats.nfev == 500


# The one contract ----------------------------------------------------------------------------------

@pytest.mark.parametrize("method, refused", [("rk4", "rtol"), ("kutta-merson", "h_min"),
                                             ("kutta-merson-adaptive", "discretisation"), ("radau", "record_every"),
                                             ("linear", "blowup")])
def test_each_method_refuses_the_options_it_does_not_take(method, refused):
    with pytest.raises(ParameterError, match=f"method {method!r} does not take {refused!r}"):
        simulate("vehicle7dof", BUMP, 0.1, dt=0.001, method=method, backend="numpy", **{refused: 1})


@needs_compiler
@pytest.mark.parametrize("method, backend", [("rk4", "c"), ("kutta-merson", "numpy"), ("kutta-merson-adaptive", "c"),
                                             ("radau", "c"), ("bdf", "numpy"), ("linear", "numpy")])
def test_every_method_returns_the_same_result_type(method, backend):
    """One result with one fixed statistics record, whatever the method; the run ends on t_end exactly."""
    res = simulate("vehicle7dof", BUMP, 0.1005, dt=0.001, method=method, backend=backend, outputs=("F_a",))
    s = res.stats
    assert (s.method, s.backend) == (method, backend)
    assert s.steps > 0 and s.nfev >= s.steps and s.seconds >= 0 and s.rejected >= 0
    assert set(s.as_dict()) == {"method", "backend", "steps", "rejected", "nfev", "njev", "seconds"}
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(0.1005, abs=1e-12)
    assert np.all(np.diff(res.t) > 0)
    assert set(res.outputs) == {"F_a", "F_1", "F_2", "F_3", "F_4"}
    assert res["z_lf"] == pytest.approx(BUMP.heights(res.t)[0], abs=1e-12)     # road heights set, not integrated


@needs_compiler
def test_methods_agree_on_one_run():
    """RK4, Kutta-Merson, adaptive, Radau and the linear method on a 1 mm bump: one trajectory (nonlinearity negligible)."""
    small = SlantedBump(height=0.001, length=9.0, lr_delay=0.37)
    runs = {m: simulate("vehicle7dof", small, 1.0, dt=0.0005, method=m, outputs=()) for m in
            ("rk4", "kutta-merson", "kutta-merson-adaptive", "radau", "linear")}
    ref = runs["rk4"]["z"]
    for m, r in runs.items():
        assert r.t.size == ref.size, m
        assert np.max(np.abs(r["z"] - ref)) <= 2e-4 * np.max(np.abs(ref)), m


def test_no_disturbance_leaves_the_vehicle_at_rest_and_any_model_takes_sampled_inputs():
    rest = simulate("vehicle7dof", None, 0.05, dt=0.001, backend="numpy")
    assert not np.any(rest["z"]) and not np.any(rest["z_lf"])
    from modelgen.simulation import FunctionInput, SampledInput
    from modelgen.symbolic.hydraulics import servo_bench
    t = np.linspace(0, 0.01, 11)
    values = np.vstack([np.full(11, 1e-4), np.zeros(11)])
    x0 = np.array([8e6, 7e6, 0, 0, 0, 0])
    a = simulate(servo_bench(), SampledInput(t, values), 0.01, dt=0.001, method="radau", backend="numpy", x0=x0)
    b = simulate(servo_bench(), FunctionInput(lambda _t: [1e-4, 0.0], 2), 0.01, dt=0.001, method="radau",
                 backend="numpy", x0=x0)
    np.testing.assert_allclose(a["p_1"], b["p_1"], rtol=1e-9)
    with pytest.raises(ShapeError, match="gives 1 disturbance inputs"):
        simulate(servo_bench(), SampledInput(t, values[:1]), 0.01, method="radau", backend="numpy", x0=x0)
    with pytest.raises(ParameterError, match="give the road heights themselves"):
        simulate("vehicle7dof", SampledInput(t, np.zeros((4, 11))), 0.01, dt=0.001, backend="numpy")
    c = simulate(servo_bench(), FunctionInput(lambda _t: [1e-4, 0.0], 2), 0.01, dt=1e-5, method="rk4",
                 backend="numpy", x0=x0, outputs=())
    assert c["p_1"][-1] == pytest.approx(b["p_1"][-1], rel=1e-6)         # the explicit loop reads it too


def test_a_linear_system_runs_on_the_linear_method():
    from modelgen.linear.system import linear_plant
    from modelgen.parameters import APPENDIX_A
    plant = linear_plant(vehicle7dof(), APPENDIX_A.defaults())
    a = simulate(plant, BUMP, 0.5, dt=0.002, method="linear")
    b = simulate("vehicle7dof", BUMP, 0.5, dt=0.002, method="linear")
    np.testing.assert_array_equal(a["z"], b["z"])
    with pytest.raises(ParameterError, match="runs on the numpy backend"):
        simulate("vehicle7dof", BUMP, 0.5, dt=0.002, method="linear", backend="c")


@needs_compiler
@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_a_step_outside_the_stability_region_is_refused_naming_the_largest_stable_one(backend):
    """Vehicle 4's observer (poles near -2253 1/s) at RK4 2 ms: refused, where it would diverge silently."""
    from modelgen.thesis.vehicles import vehicle
    c = vehicle(4).controller
    with pytest.raises(ParameterError, match=r"largest stable step is 0\.00124 s"):
        simulate("vehicle7dof", BUMP, 0.024, dt=0.002, controller=c, backend=backend)
    ok = simulate("vehicle7dof", BUMP, 0.024, dt=0.0012, controller=c, backend=backend, outputs=())
    assert np.abs(ok["z"]).max() < 1e-3


def test_a_bump_shorter_than_the_step_is_refused():
    with pytest.raises(ParameterError, match="the integrator would step over it"):
        simulate("vehicle7dof", SlantedBump(height=0.05, length=1e-6), 1.0, dt=0.001, backend="numpy")


def test_stability_polynomials_are_the_tableaux_stability_functions():
    """R(z) of the explicit methods, from b^T A^k 1, against 1 + z b^T (I - zA)^-1 1 solved, and RK4's closed form."""
    from modelgen.simulation.methods import _TABLEAUX, _stability_polynomial, stability_function
    z = np.array([-2.5, -1 + 2j, 0.3j, -0.01, -2.78 + 0.1j])
    for method, (A, b) in _TABLEAUX.items():
        solved = [1 + zi * b @ np.linalg.solve(np.eye(len(b)) - zi * A, np.ones(len(b))) for zi in z]
        assert np.allclose(stability_function(method, z), solved, rtol=1e-14, atol=1e-15)
    assert np.allclose(_stability_polynomial("rk4"), [1, 1, 1 / 2, 1 / 6, 1 / 24], rtol=1e-15)
    assert np.allclose(_stability_polynomial("kutta-merson"), [1, 1, 1 / 2, 1 / 6, 1 / 24, 1 / 144], rtol=1e-15)


@needs_compiler
def test_the_step_check_uses_closed_loops_matrix(v7):
    """check_step builds eq 3.52's closed loop from the run's own matrices: the same as closed_loop() for vehicle 4."""
    from modelgen.linear.system import LinearSystem, closed_loop
    from modelgen.simulation.simulate import _problem
    from modelgen.thesis.vehicles import vehicle
    cm, _ = v7
    v4 = vehicle(4)
    q = _problem(cm, BUMP, 0.5, dt=5e-4, method="rk4", controller=v4.controller, params=v4.params, x0=None,
                 xc0=None, outputs=None, backend=None, options={})
    x0, xc0 = q.y0[:cm.n_x], q.y0[cm.n_x:]
    u0 = q.control(x0, xc0)[0]
    Jx = cm.jacobian(0.0, x0, u0, q.inputs(0.0), q.p)
    Ju = cm.input_jacobian(0.0, x0, u0, q.inputs(0.0), q.p)
    plant = LinearSystem(Jx, Ju, np.zeros((0, cm.n_x)), np.zeros((0, cm.n_u)), cm.state_names, cm.input_names, (),
                         control_inputs=cm.input_names)
    ref = closed_loop(plant, v4.controller, outputs=()).A
    ours = np.block([[Jx - Ju @ (q.Dc @ q.M), -Ju @ q.Cc], [q.Bc @ q.M, q.Ac]])
    assert ours.shape == (32, 32)
    assert np.allclose(ours, ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    with pytest.raises(ParameterError, match="outside the stability region"):
        METHODS["rk4"].check_step(dataclasses.replace(q, dt=0.05))


def test_the_c_system_of_a_problem_with_misshapen_controller_matrices_is_refused_by_name(v7):
    """What reaches the generated C is checked first: a 1-D matrix by Python, a wrong size by the C's own check."""
    v7 = v7[0]
    q = prepare(v7, METHODS["rk4"], SlantedBump(height=0.05), 0.01, dt=1e-3, controller=None, params=None,
                outputs=())
    with pytest.raises(ShapeError, match=r"^`Dc` must be 2-dimensional \(found shape \(4,\)\)$"):
        v7.run_loop(dataclasses.replace(q, Dc=np.zeros(4)))
    with pytest.raises(ShapeError, match=r"controller's matrices do not fit the model \(M \(1, 17\)"):
        v7.run_loop(dataclasses.replace(q, M=np.zeros((1, 17))))
    ran = v7.run_loop(q)                                    # the problem itself still runs
    assert ran.stats.steps == 10


@needs_compiler
def test_initial_states_by_name_are_the_vectors_in_order_everywhere():
    """``x0={"z": 0.02}`` (and ``xc0`` by the controller's state names) is the vector with that entry and zeros:
    the same bits in simulate, simulate_batch (shared and one per run), sweep and a sensitivities run."""
    pytest.importorskip("pandas")
    from modelgen.simulation.sweep import sweep
    from modelgen.thesis.vehicles import vehicle

    m = load("vehicle7dof", verbose=False)
    names = list(m.state_names)
    vec = np.zeros(len(names))
    vec[names.index("z")], vec[names.index("phi")] = 0.02, -0.01
    by_name = {"z": 0.02, "phi": -0.01}
    bump = SlantedBump(height=0.05)
    same = lambda a, b: all(np.array_equal(a.states[n], b.states[n]) for n in a.states)
    assert same(simulate(m, bump, 0.3, dt=1e-3, x0=by_name), simulate(m, bump, 0.3, dt=1e-3, x0=vec))
    batch = simulate_batch(m, bump, 0.3, dt=1e-3, x0=[by_name, {"z": 0.01}, vec])
    assert same(batch[0], batch[2]) and batch[1].states["z"][0] == 0.01 and batch[1].states["phi"][0] == 0.0
    shared = simulate_batch(m, bump, 0.3, dt=1e-3, x0=by_name, params=[None, {"k_f": 14000.0}])
    assert same(shared[0], batch[0])
    metric = {"z_end": lambda r: float(r.states["z"][-1])}
    grid = {"k_f": [12000.0, 14000.0]}
    assert (sweep(m, bump, 0.3, dt=1e-3, params=grid, x0=by_name, metrics=metric, progress=False)["z_end"].tolist()
            == sweep(m, bump, 0.3, dt=1e-3, params=grid, x0=vec, metrics=metric, progress=False)["z_end"].tolist())
    a = simulate(m, bump, 0.3, dt=1e-3, x0=by_name, sensitivities=["k_f"])
    b = simulate(m, bump, 0.3, dt=1e-3, x0=vec, sensitivities=["k_f"])
    assert same(a, b) and same(a.sensitivities["k_f"], b.sensitivities["k_f"])
    v4 = vehicle(4)                                    # the observer's estimates by name
    cnames = list(v4.controller.state_names)
    xc = np.zeros(len(cnames))
    xc[cnames.index("z'_hat")] = 0.02
    kw = dict(dt=1e-3, controller=v4.controller, params=v4.params)
    assert same(simulate(m, bump, 0.3, xc0={"z'_hat": 0.02}, **kw), simulate(m, bump, 0.3, xc0=xc, **kw))
    with pytest.raises(ParameterError, match=r"`x0` sets 'zz', which is not a state \(its states: phid, thd"):
        simulate(m, bump, 0.3, dt=1e-3, x0={"zz": 1.0})
    with pytest.raises(ParameterError, match=r"`x0\['z'\]` must be finite"):
        simulate_batch(m, bump, 0.3, dt=1e-3, x0=[by_name, {"z": float("nan")}])
    with pytest.raises(ParameterError, match="`xc0` sets 'z_hat', which is not a state"):
        simulate(m, bump, 0.3, xc0={"z_hat": 0.02}, **kw)


@needs_compiler
@pytest.mark.parametrize("backend", ["c", "numpy"])
def test_an_initial_value_of_a_road_height_state_is_refused_not_discarded(backend):
    """The road sets a road-height state at every step, t = 0 included: x0 = {"z_lf": 0.02} came out as 0 (on
    both backends, in a batch and in a sweep) and moved nothing. It is refused, naming the state; a zero there, and
    the other states, are taken as before."""
    road = SlantedBump(height=0.05, lr_delay=0.02)
    for call in (lambda x0: simulate("vehicle7dof", road, 0.2, dt=1e-3, x0=x0, backend=backend),
                 lambda x0: simulate("vehicle7dof", None, 0.2, dt=1e-3, x0=x0, backend=backend),
                 lambda x0: simulate_batch("vehicle7dof", road, 0.2, dt=1e-3, x0=[{"z": 0.01}, x0], backend=backend)):
        with pytest.raises(ParameterError, match=r"`x0` sets 'z_lf' of 'vehicle7dof', a road-height state"):
            call({"z_lf": 0.02, "z": 0.01})
    run = simulate("vehicle7dof", road, 0.2, dt=1e-3, x0={"z_lf": 0.0, "z": 0.01}, backend=backend)
    assert run.states["z"][0] == 0.01 and run.states["z_lf"][0] == 0.0
    # the road's own height at t = 0 is no value of x0's own: a road that starts 2 cm up takes it, and x0 not naming
    # the road heights leaves them to the road
    t = np.linspace(0.0, 1.0, 101)
    raised = SampledRoad(t=t, heights_table=np.tile(0.02 + 0.01 * t, (4, 1)))
    for x0 in ({"z_lf": 0.02, "z": 0.01}, {"z": 0.01}, None):
        assert simulate("vehicle7dof", raised, 0.2, dt=1e-3, x0=x0, backend=backend).states["z_lf"][0] == 0.02
    with pytest.raises(ParameterError, match="`x0` sets 'z_lf' of 'vehicle7dof', a road-height state"):
        simulate("vehicle7dof", raised, 0.2, dt=1e-3, x0={"z_lf": 0.0}, backend=backend)
    full = np.zeros(18)                  # an array's zeros in the road heights' slots are its placeholders
    full[4] = 0.01
    assert simulate("vehicle7dof", raised, 0.2, dt=1e-3, x0=full, backend=backend).states["z_lf"][0] == 0.02
    full[14] = 0.03
    with pytest.raises(ParameterError, match="`x0` sets 'z_lf' of 'vehicle7dof', a road-height state"):
        simulate("vehicle7dof", raised, 0.2, dt=1e-3, x0=full, backend=backend)


@needs_compiler
def test_a_blow_up_says_how_to_raise_the_limit_and_a_nan_says_the_right_hand_side_is_not_a_number():
    """A chamber filling to 2e7 Pa from rest passes the default limit (1e6 times the largest initial value): the
    message names `blowup=`, with which the run is the closed form; a right-hand side that is NaN from the start is
    not called a step too large."""
    import sympy as sp
    from modelgen import Catalogue, Model, ParameterSpec

    cat = Catalogue("chamber", [ParameterSpec("P_s", 2e7, "Pa", "positive", "supply"),
                                ParameterSpec("tau", 0.05, "s", "positive", "filling time"),
                                ParameterSpec("k", 4.0, "-", "positive", "a gain")])
    P_s, tau, k = cat.symbols
    p, x = sp.symbols("p x", real=True)
    model = Model("chamber", (p, x), (), (), [(P_s - p) / tau, -x / (k - 4)], cat)
    with pytest.raises(SimulationError, match=r"state 'x' = nan .*the right-hand side is not a number there"):
        simulate(model, None, 0.5, dt=1e-3, x0=[0.0, 1.0])
    with pytest.raises(SimulationError, match=r"state 'p' = .*raise the limit: `blowup=`"):
        simulate(model, None, 0.5, dt=1e-3, params={"k": 5.0})
    run = simulate(model, None, 0.5, dt=1e-3, params={"k": 5.0}, blowup=1e9)
    np.testing.assert_allclose(run.states["p"], 2e7 * (1 - np.exp(-run.t / 0.05)), rtol=1e-8, atol=1e-3)


@needs_compiler
def test_a_road_s_rear_tyres_follow_the_model_s_wheelbase_run_by_run():
    """A road leaves its wheelbase to the model (``wheelbase=None``): the rear tyres meet the bump (a + b) / speed
    after the front ones at each run's a and b (the thesis's 2.663 m whatever the model was used before, while the
    frequency responses took a + b), in a batch lane by lane; the thesis's own car gets the same bits as before,
    and a wheelbase given is kept."""
    from modelgen.thesis.roadfit import road_case

    road = road_case("bump").road
    assert road.wheelbase is None
    m = load("vehicle7dof")
    b = m.parameter_vector()[m.parameter_names.index("b")]
    batch = simulate_batch("vehicle7dof", road, 0.4, dt=1e-4, params=[{"a": a} for a in (0.9, 1.2, 1.5, 1.8)])
    for a, run in zip((0.9, 1.2, 1.5, 1.8), batch):
        met = run.t[np.argmax(run.states["z_lr"] > 0)]          # the first sample on the bump
        assert 0 < met - (a + b) / road.speed <= 1e-4 + 1e-12
        assert run.info["lanes"] == 4
        assert np.array_equal(run.states["z"], simulate("vehicle7dof", road, 0.4, dt=1e-4, params={"a": a}).states["z"])
    thesis = simulate("vehicle7dof", road, 0.4, dt=1e-4)
    given = simulate("vehicle7dof", dataclasses.replace(road, wheelbase=float(sum(
        m.parameter_vector()[[m.parameter_names.index("a"), m.parameter_names.index("b")]]))), 0.4, dt=1e-4)
    assert np.array_equal(thesis.states["z"], given.states["z"])
    kept = simulate("vehicle7dof", dataclasses.replace(road, wheelbase=4.0), 0.4, dt=1e-4, params={"a": 0.9})
    assert 0 < kept.t[np.argmax(kept.states["z_lr"] > 0)] - 4.0 / road.speed <= 1e-4 + 1e-12


@needs_compiler
def test_an_adaptive_step_s_floor_above_the_output_interval_is_refused():
    """Every step of the adaptive method lands on the output times, so an ``h_min`` at or above ``dt`` (or
    ``t_end``) bounds nothing: it was taken and ignored."""
    road = SlantedBump(height=0.05, lr_delay=0.02)
    with pytest.raises(ParameterError, match=r"`h_min` = 0.1 s is not below the output interval \(dt = 0.001 s"):
        simulate("vehicle7dof", road, 0.5, dt=1e-3, method="kutta-merson-adaptive", h_min=0.1)
    with pytest.raises(ParameterError, match="t_end = 0.05 s"):
        simulate("vehicle7dof", road, 0.05, dt=1.0, method="kutta-merson-adaptive", h_min=0.06)
    assert simulate("vehicle7dof", road, 0.05, dt=1e-2, method="kutta-merson-adaptive", h_min=1e-6).t[-1] == 0.05
