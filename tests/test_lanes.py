"""The batch kernel (templates/lanes.c.j2): lane by lane what the scalar loop computes; its sine and cosine; its refusals."""

import dataclasses

import mpmath
import numpy as np
import pytest
import sympy as sp
from _codegen_support import HAVE_COMPILER

import modelgen
from modelgen import Catalogue, Model, ParameterSpec
from modelgen.errors import ParameterError, SimulationError
from modelgen.simulation.lanes import ISAS, LANES, MAX_BLOCKS, best_isa, lane_key, run_lanes
from modelgen.simulation.roads import SampledRoad, SlantedBump, Step
from modelgen.simulation.simulate import _problem, simulate_batch

pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")]

RTOL = 1e-12     # of each quantity's peak, lane by lane (the "identical to 1e-12 relative")


def _problems(model, roads, t_end, dt, params, method="rk4", controllers=None, x0=None, outputs=None, **options):
    controllers = controllers if controllers is not None else [None] * len(params)
    return [_problem(model, r, t_end, dt=dt, method=method, controller=c, params=p, x0=x0, xc0=None,
                     outputs=outputs, backend=None, options=dict(options))
            for p, r, c in zip(params, roads, controllers)]


def _agree(scalar, lanes, rtol=RTOL):
    """Every state and output of two runs within rtol of its peak; the same grid and counts.

    A quantity that is round-off only (roll on a symmetric road, ~1e-19) is measured against 1e-9 of the
    largest peak of its table instead of its own.
    """
    assert np.array_equal(scalar.t, lanes.t)
    assert scalar.stats.steps == lanes.stats.steps and scalar.stats.nfev == lanes.stats.nfev
    worst = 0.0
    for table in ("states", "outputs"):
        a, b = getattr(scalar, table), getattr(lanes, table)
        assert set(a) == set(b)
        floor = 1e-9 * max((np.max(np.abs(np.asarray(v)), initial=0.0) for v in a.values()), default=0.0)
        for name in a:
            x, y = np.asarray(a[name]), np.asarray(b[name])
            assert x.shape == y.shape, name
            scale = max(np.max(np.abs(x), initial=0.0), floor)
            err = np.max(np.abs(x - y), initial=0.0) / scale if scale > 0 else np.max(np.abs(y), initial=0.0)
            assert err <= rtol, (table, name, err)
            worst = max(worst, err)
    return worst


def _varied(model, n, seed, names=("k_f", "k_r", "c_f", "c_r"), spread=0.2):
    rng = np.random.default_rng(seed)
    p0 = model.parameter_vector()
    out = []
    for _ in range(n):
        p = p0.copy()
        for name in names:
            p[model.parameter_names.index(name)] *= rng.uniform(1 - spread, 1 + spread)
        out.append(p)
    return out


@pytest.fixture(scope="module")
def passive():
    return modelgen.load("vehicle7dof", verbose=False)


@pytest.fixture(scope="module")
def onoff():
    return modelgen.load("vehicle7dof_onoff", verbose=False)


# --- the kernel's sine and cosine --------------------------------------------------------------------

def _ulps(values, exact):
    exact_f = np.array([float(e) for e in exact])
    err = np.array([float(abs(mpmath.mpf(v) - e)) for v, e in zip(values, exact)])
    return np.max(err / np.spacing(np.abs(exact_f)))


def _sincos(model, x):
    x = np.ascontiguousarray(x, dtype=float)
    s, c, bad = np.empty_like(x), np.empty_like(x), np.zeros(x.size, dtype=np.int32)
    ffi = model._ffi
    model._f["lanes_sincos"](ffi.from_buffer("double[]", x), ffi.from_buffer("double[]", s),
                             ffi.from_buffer("double[]", c), ffi.from_buffer("int32_t[]", bad), x.size)
    return s, c, bad


def test_sine_and_cosine_are_within_two_ulp_of_mpmath(passive):
    mpmath.mp.prec = 160
    rng = np.random.default_rng(3)
    k = rng.integers(-500_000, 500_000, 400)
    near = np.array([float(mpmath.mpf(int(j)) * mpmath.pi / 2) for j in k])   # the worst cancellations
    samples = [rng.uniform(-1e-3, 1e-3, 300), rng.uniform(-4, 4, 600), rng.uniform(-1e3, 1e3, 400),
               rng.uniform(-8.2e5, 8.2e5, 400), near + rng.integers(-2, 3, near.size) * np.spacing(near)]
    for x in samples:
        s, c, bad = _sincos(passive, x)
        assert not bad.any()
        assert _ulps(s, [mpmath.sin(mpmath.mpf(v)) for v in x]) <= 2.0
        assert _ulps(c, [mpmath.cos(mpmath.mpf(v)) for v in x]) <= 2.0


def test_sine_and_cosine_flag_an_argument_beyond_their_range_and_pass_nan(passive):
    s, c, bad = _sincos(passive, [0.0, -0.0, 823_549.0, 823_550.0, -1e7, np.inf, np.nan])
    assert bad.tolist() == [0, 0, 0, 1, 1, 1, 0]
    assert s[0] == 0.0 and c[0] == 1.0 and c[1] == 1.0
    assert np.isnan(s[6]) and np.isnan(c[6])


def _scalar_sincos(model, x):
    x = np.ascontiguousarray(x, dtype=float)
    s, c = np.empty_like(x), np.empty_like(x)
    ffi = model._ffi
    model._f["sincos"](ffi.from_buffer("double[]", x), ffi.from_buffer("double[]", s), ffi.from_buffer("double[]", c),
                       x.size)
    return s, c


def test_the_scalar_code_s_sine_and_cosine_are_the_kernel_s_bit_for_bit(passive):
    """In the kernel's range the scalar mg_sincos is the kernel's arithmetic, its shortcut below 0.78 included."""
    mpmath.mp.prec = 160
    rng = np.random.default_rng(5)
    edge = np.array([0.78, np.pi / 4])
    samples = [rng.uniform(-1e-3, 1e-3, 300), rng.uniform(-4, 4, 600), rng.uniform(-8.2e5, 8.2e5, 400),
               np.concatenate([edge, -edge, np.nextafter(edge, 0), np.nextafter(edge, 9), [0.0, -0.0, 823_549.0]])]
    for x in samples:
        s, c = _scalar_sincos(passive, x)
        ks, kc, bad = _sincos(passive, x)
        assert not bad.any()
        assert s.tobytes() == ks.tobytes() and c.tobytes() == kc.tobytes()      # signs of zero included
        assert _ulps(s, [mpmath.sin(mpmath.mpf(v)) for v in x]) <= 2.0
        assert _ulps(c, [mpmath.cos(mpmath.mpf(v)) for v in x]) <= 2.0


def test_beyond_the_kernel_s_range_the_scalar_code_takes_libm_s_sine_and_cosine(passive):
    import math

    x = np.array([823_550.0, -1e7, 3.0e15, 1e300, np.inf, -np.inf, np.nan])
    s, c = _scalar_sincos(passive, x)
    for v, sv, cv in zip(x[:4], s, c):
        assert sv == math.sin(v) and cv == math.cos(v)
    assert np.isnan(s[4:]).all() and np.isnan(c[4:]).all()


# --- lane by lane the scalar loop ---------------------------------------------------------------------

@pytest.mark.parametrize("name", ["vehicle7dof", "vehicle7dof_onoff"])
@pytest.mark.parametrize("method", ["rk4", "kutta-merson"])
def test_every_lane_is_its_scalar_run_bit_for_bit(name, method):
    """The same operations in the same order and the same sine and cosine: every recorded number is equal."""
    model = modelgen.load(name, verbose=False)
    rng = np.random.default_rng(2)
    params = _varied(model, 11, 3)
    roads = [SlantedBump(height=rng.uniform(0.02, 0.08), lr_delay=rng.uniform(0.0, 0.05)) for _ in params]
    kw = dict(dt=1e-3, params=params, method=method, outputs=list(model.output_names), record_every=2)
    scalar = simulate_batch(model, roads, 1.0, vectorise=False, **kw)
    lanes = simulate_batch(model, roads, 1.0, **kw)
    assert [r.info.get("lanes") for r in lanes] == [8] * 8 + [3] * 3
    for a, b in zip(scalar, lanes):
        assert a.t.tobytes() == b.t.tobytes()
        for table in ("states", "outputs"):               # the outputs hold the control inputs too
            x, y = getattr(a, table), getattr(b, table)
            assert list(x) == list(y)
            for key in x:
                assert np.asarray(x[key]).tobytes() == np.asarray(y[key]).tobytes(), (table, key)


@pytest.mark.parametrize("method", ["rk4", "kutta-merson"])
def test_every_lane_of_a_passive_batch_is_its_scalar_run(passive, method):
    """11 runs (one full kernel call, one padded), each with its own parameters and bump, every output recorded."""
    rng = np.random.default_rng(1)
    params = _varied(passive, 11, 2)
    roads = [SlantedBump(height=rng.uniform(0.02, 0.08), lr_delay=rng.uniform(0.0, 0.05)) for _ in params]
    outputs = list(passive.output_names)
    scalar = simulate_batch(passive, roads, 2.0, dt=1e-3, params=params, method=method, outputs=outputs,
                            vectorise=False)
    lanes = simulate_batch(passive, roads, 2.0, dt=1e-3, params=params, method=method, outputs=outputs)
    assert [r.info.get("lanes") for r in lanes] == [8] * 8 + [3] * 3
    assert all("lanes" not in r.info for r in scalar)
    for a, b in zip(scalar, lanes):
        _agree(a, b)


@pytest.mark.parametrize("road_kind", ["step", "sampled"])
def test_on_off_dampers_switch_lane_by_lane_as_the_scalar_loop_does(onoff, road_kind):
    rng = np.random.default_rng(4)
    params = _varied(onoff, 9, 5, names=("c_f", "c_r", "c_low"), spread=0.5)
    if road_kind == "step":
        roads = [Step(height=rng.uniform(0.02, 0.1), rise=0.1) for _ in params]
    else:
        t = np.linspace(0.0, 1.5, 301)
        roads = [SampledRoad(t, 0.01 * np.sin(2 * np.pi * rng.uniform(1, 8) * t[None, :] + rng.uniform(0, 6, (4, 1))))
                 for _ in params]
    scalar = simulate_batch(onoff, roads, 1.5, dt=1e-3, params=params, record_every=3, vectorise=False)
    lanes = simulate_batch(onoff, roads, 1.5, dt=1e-3, params=params, record_every=3)
    assert [r.info.get("lanes") for r in lanes] == [8] * 8 + [None]    # the ninth alone: the scalar loop
    for a, b in zip(scalar, lanes):
        _agree(a, b)


def test_observer_vehicles_with_a_controller_of_their_own_in_every_lane(passive):
    from modelgen.thesis.vehicles import vehicle
    v4 = vehicle(4)
    c = v4.controller
    controllers = [dataclasses.replace(c, Dc=c.Dc * f, Cc=c.Cc * f, Bc=c.Bc * g)
                   for f, g in ((1.0, 1.0), (0.8, 1.1), (1.2, 0.9), (0.9, 1.0), (1.1, 1.05))]
    road = SlantedBump(height=0.05, lr_delay=0.02)
    kw = dict(dt=5e-4, params=v4.params, controllers=controllers, outputs=["F_a", "F_d", "defl_a"])
    scalar = simulate_batch(passive, road, 1.0, vectorise=False, **kw)
    lanes = simulate_batch(passive, road, 1.0, **kw)
    assert lanes[0].info["lanes"] == 5
    for a, b in zip(scalar, lanes):
        _agree(a, b)
    assert not np.allclose(lanes[0]["F_1"], lanes[1]["F_1"])       # the lanes did run different controllers


def test_hydraulic_vehicle_from_its_operating_point():
    from modelgen.symbolic.hydraulics import hydraulic_vehicle
    from modelgen.thesis.hydraulic import MODEL_NAME
    from modelgen.thesis.vehicles import vehicle
    from modelgen.thesis.hydraulic import widen
    model = hydraulic_vehicle()
    cm = modelgen.load(MODEL_NAME, verbose=False)
    c = widen(vehicle(2, "thesis").controller, len(model.states))
    x0 = model.rest_state()
    roads = [SlantedBump(height=h, lr_delay=0.02) for h in (0.03, 0.05, 0.07)]
    problems = _problems(cm, roads, 0.5, 1e-3, [None] * 3, controllers=[c] * 3, x0=x0)
    lanes = run_lanes(problems)
    for q, b in zip(problems, lanes):
        _agree(cm.run_loop(q), b)
    # the same through simulate_batch, which takes the operating point for every run or one per run
    batch = simulate_batch(cm, roads, 0.5, dt=1e-3, controllers=c, x0=x0)
    per_run = simulate_batch(cm, roads, 0.5, dt=1e-3, controllers=c, x0=np.tile(x0, (3, 1)))
    for q, b, r in zip(problems, batch, per_run):
        assert b.info["lanes"] == 3
        _agree(cm.run_loop(q), b)
        assert all(np.array_equal(b.states[name], r.states[name]) for name in b.states)
    with pytest.raises(ParameterError, match="`x0` must be one initial state"):
        simulate_batch(cm, roads, 0.5, dt=1e-3, controllers=c, x0=np.zeros((3, 2, 2)))
    with pytest.raises(Exception, match="batch of 3"):
        simulate_batch(cm, roads, 0.5, dt=1e-3, controllers=c, x0=np.tile(x0, (2, 1)))


def test_the_instruction_sets_give_the_same_numbers(onoff):
    params = _varied(onoff, 8, 7)
    roads = [SlantedBump(height=0.05, lr_delay=0.02)] * 8
    problems = _problems(onoff, roads, 0.6, 1e-3, params)
    levels = [isa for isa, code in ISAS.items() if code <= ISAS[best_isa(onoff)]]
    runs = {isa: run_lanes(problems, isa=isa) for isa in levels}
    for isa in levels:
        assert all(r.info["lanes_isa"] == isa for r in runs[isa])
        for a, b in zip(runs["baseline"], runs[isa]):
            for name in a.states:
                assert np.array_equal(a.states[name], b.states[name]), (isa, name)
    with pytest.raises(ParameterError, match="`isa` must be one of"):
        run_lanes(problems, isa="sse9")


# --- per-lane status ------------------------------------------------------------------------------------

def test_a_lane_that_blows_up_stops_alone_with_the_scalar_loops_error(passive):
    small = _problems(passive, [SlantedBump(height=0.01, lr_delay=0.02)], 1.0, 1e-3, [None])[0]
    limit = 2.0 * max(np.max(np.abs(v)) for v in passive.run_loop(small).states.values())
    heights = [0.01, 0.1, 0.01, 0.15, 0.01]        # ten times the bump: ten times every state, beyond the limit
    roads = [SlantedBump(height=h, lr_delay=0.02) for h in heights]
    problems = _problems(passive, roads, 1.0, 1e-3, [None] * 5, blowup=limit)
    results = run_lanes(problems)
    for q, h, r in zip(problems, heights, results):
        if h > 0.05:
            with pytest.raises(SimulationError) as scalar_error:
                passive.run_loop(q)
            assert isinstance(r, SimulationError) and str(r) == str(scalar_error.value)
            assert "blew up" in str(r)
        else:
            _agree(passive.run_loop(q), r)
    with pytest.raises(SimulationError, match=r"^run 1 of the batch: .*blew up"):
        simulate_batch(passive, roads, 1.0, dt=1e-3, blowup=limit)


def _forced(name="forced"):
    """x'' = -k x - c x' + sin(omega t): a sine whose argument passes the kernel's range at omega t = 823,550."""
    cat = Catalogue(name, [ParameterSpec("k", 4.0, "1/s2", "positive", "stiffness"),
                           ParameterSpec("c", 0.5, "1/s", "positive", "damping"),
                           ParameterSpec("omega", 1.0, "1/s", "positive", "forcing frequency")])
    x, v, w = sp.symbols("x v w", real=True)
    t = modelgen.symbolic.model.TIME
    k, c, om = cat.symbol("k"), cat.symbol("c"), cat.symbol("omega")
    return Model(name, (x, v), (), (w,), [v, -k * x - c * v + sp.sin(om * t) + w], cat, outputs={"f": sp.cos(om * t)})


def test_a_lane_whose_sine_argument_leaves_the_range_is_run_by_the_scalar_loop(tmp_path, monkeypatch):
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    m = modelgen.load(_forced(), verbose=False)
    # omega t reaches 1e6 * 1.0 s: beyond the range after 0.82 s, for the two fast lanes only
    params = [{"omega": om} for om in (1.0, 1e6, 3.0, 2e6, 5.0)]
    from modelgen.simulation.roads import SampledInput
    road = SampledInput([0.0, 1.0], np.zeros((1, 2)))
    problems = _problems(m, [road] * 5, 1.0, 1e-3, params, outputs=["f"])
    results = run_lanes(problems)
    for q, r, p in zip(problems, results, params):
        scalar = m.run_loop(q)
        if p["omega"] > 1e5:                              # the scalar loop's own run, bit for bit
            assert "lanes" not in r.info
            assert np.array_equal(scalar.states["x"], r.states["x"])
        else:
            assert r.info["lanes"] == 5
            _agree(scalar, r)


@pytest.mark.parametrize("record_every", [1, 3])
def test_a_lane_whose_output_alone_leaves_the_sine_s_range_is_run_by_the_scalar_loop(tmp_path, monkeypatch,
                                                                                     record_every):
    """The output's sine is computed with the next step's first stage at recorded steps: its range is checked
    there, and the lane is run again by the scalar loop as when the record computed it."""
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    cat = Catalogue("forced_out", [ParameterSpec("k", 4.0, "1/s2", "positive", "stiffness"),
                                   ParameterSpec("omega", 1.0, "1/s", "positive", "output frequency")])
    x, v, w = sp.symbols("x v w", real=True)
    t = modelgen.symbolic.model.TIME
    m = modelgen.load(Model("forced_out", (x, v), (), (w,), [v, -cat.symbol("k") * x + w], cat,
                            outputs={"f": sp.sin(cat.symbol("omega") * t)}), verbose=False)
    from modelgen.simulation.roads import SampledInput
    road = SampledInput([0.0, 1.0], np.ones((1, 2)))
    params = [{"omega": om} for om in (1.0, 1e6, 3.0, 2e6, 5.0)]
    problems = _problems(m, [road] * 5, 1.0, 1e-3, params, outputs=["f"], record_every=record_every)
    for q, r, p in zip(problems, run_lanes(problems), params):
        scalar = m.run_loop(q)
        assert ("lanes" in r.info) == (p["omega"] < 1e5)
        for table in ("states", "outputs"):
            for key, value in getattr(scalar, table).items():
                assert np.array_equal(value, getattr(r, table)[key], equal_nan=True), (p, table, key)


def _pendulum(name="pendulum"):
    """theta'' = -(g/l) sin(theta) - c theta' + w cos(theta): angles far beyond pi/4, outputs of both."""
    cat = Catalogue(name, [ParameterSpec("g_l", 9.81, "1/s2", "positive", "gravity over length"),
                           ParameterSpec("c", 0.3, "1/s", "nonnegative", "damping")])
    th, om, w = sp.symbols("theta omega w", real=True)
    g_l, c = cat.symbol("g_l"), cat.symbol("c")
    return Model(name, (th, om), (), (w,), [om, -g_l * sp.sin(th) - c * om + w * sp.cos(th)], cat,
                 outputs={"height": -sp.cos(th), "across": sp.sin(th), "drive": w * sp.cos(2 * th)})


def test_lanes_whose_angles_cross_pi_over_4_are_their_scalar_runs_bit_for_bit(tmp_path, monkeypatch):
    """Blocks that go between the kernel's small-angle loop and its general one as the pendulums swing."""
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    m = modelgen.load(_pendulum(), verbose=False)
    from modelgen.simulation.roads import SampledInput
    road = SampledInput([0.0, 0.5, 1.0, 3.0], [[0.0, 8.0, -6.0, 0.0]])
    amplitudes = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7) + (0.79, 1.2, 2.0, 2.8, 3.1, -0.5, -3.0)
    x0 = [np.array([a, 0.0]) for a in amplitudes]
    params = [{"g_l": g, "c": 0.02 * k} for k, g in enumerate(np.linspace(4.0, 20.0, len(x0)))]
    kw = dict(dt=1e-3, params=params, x0=x0, outputs=list(m.output_names), blowup=1e7)   # one limit: one kernel call
    scalar = simulate_batch(m, road, 3.0, vectorise=False, **kw)
    lanes = simulate_batch(m, road, 3.0, **kw)
    assert [r.info.get("lanes") for r in lanes] == [8] * 8 + [7] * 7
    # the first block is all below pi/4 at some steps and not at others; the second mostly beyond
    small = np.all([np.abs(r.states["theta"]) < 0.78 for r in scalar[:8]], axis=0)
    assert small.any() and not small.all()
    assert max(np.max(np.abs(r.states["theta"])) for r in scalar[8:]) > np.pi / 2
    for a, b in zip(scalar, lanes):
        for table in ("states", "outputs"):
            for key, v in getattr(a, table).items():
                assert np.asarray(v).tobytes() == np.asarray(getattr(b, table)[key]).tobytes(), (table, key)
    # the steps after a recorded one have the outputs from their first stage, in both loops: the states are the
    # same bits when every 7th step records two outputs (in another order), far beyond pi/4 too
    kw.update(outputs=["drive", "height"], record_every=7)
    for vectorise, full in ((False, scalar), (True, lanes)):
        for a, b in zip(full, simulate_batch(m, road, 3.0, vectorise=vectorise, **kw)):
            assert b.info.get("lanes") == a.info.get("lanes")
            for table in ("states", "outputs"):
                for key, v in getattr(b, table).items():
                    want = np.asarray(getattr(a, table)[key])
                    assert np.concatenate([want[:-1:7], want[-1:]]).tobytes() == np.asarray(v).tobytes(), (table, key)


def test_a_stop_request_interrupts_every_lane(passive):
    problems = _problems(passive, [SlantedBump(height=0.05)] * 3, 1.0, 1e-3, [None] * 3)
    results = run_lanes(problems, stop=np.ones(1, dtype=np.int32))
    assert all(isinstance(r, KeyboardInterrupt) for r in results)


# --- what the kernel takes and refuses ------------------------------------------------------------------

def test_runs_go_through_the_kernel_only_together_with_their_like(passive):
    road, step = SlantedBump(height=0.05), Step(height=0.05)
    p = _problems(passive, [road, step, road], 0.5, 1e-3, [None] * 3)
    assert lane_key(p[0]) == lane_key(p[2]) != lane_key(p[1])
    adaptive = _problems(passive, [road], 0.5, 1e-2, [None], method="kutta-merson-adaptive")[0]
    assert lane_key(adaptive) is None
    with pytest.raises(Exception, match="share a lane_key"):
        run_lanes(p)
    with pytest.raises(Exception, match=f"1 to {LANES * MAX_BLOCKS} problems"):
        run_lanes(p[:1] * (LANES * MAX_BLOCKS + 1))
    batch = simulate_batch(passive, [road, road], 0.5, dt=1e-2, method="kutta-merson-adaptive")
    assert all("lanes" not in r.info for r in batch)


def test_the_c_refuses_sizes_it_was_not_built_for_and_writes_nothing(passive):
    ffi, f = passive._ffi, passive._f
    q = _problems(passive, [SlantedBump(height=0.05)], 0.1, 1e-3, [None])[0]
    keep = []

    def buf(a, kind="double"):
        keep.append(a)
        return ffi.from_buffer(f"{kind}[]", a)

    def call(lanes=LANES, n_y=None, n_p=None, isa=-1, n_live=LANES, n_lanes=None):
        s = ffi.new("vehicle7dof_lanes *")
        s.lanes, s.isa, s.n_live = lanes, isa, n_live
        s.p, s.n_p = buf(np.repeat(q.p, LANES)), q.p.size if n_p is None else n_p
        s.road_kind, s.n_road, s.road = q.road_kind, q.road_params.size, buf(np.repeat(q.road_params, LANES))
        s.ny = s.nc = 0
        z = np.zeros(1)
        for k, (r, c) in {"M": (0, passive.n_x), "Dc": (passive.n_u, 0), "Ac": (0, 0), "Bc": (0, 0),
                          "Cc": (passive.n_u, 0)}.items():
            setattr(s, k, buf(z))
            setattr(s, f"{k}_rows", r)
            setattr(s, f"{k}_cols", c)
        o = ffi.new("vehicle7dof_options *")
        o.method, o.t_end, o.dt, o.n_steps, o.record_every = 0, 0.1, 1e-3, 100, 1
        o.blowup, o.max_steps, o.n_y0 = 1e6, 1000, q.y0.size
        rec = ffi.new("vehicle7dof_record *")
        t = np.full(101, 7.0)
        y = np.full((n_live + 1) * 101 * q.y0.size, 7.0)        # the runs' blocks and one more, never written
        u = np.full((n_live + 1) * 101 * passive.n_u, 7.0)
        rec.n_rec, rec.n_y, rec.n_u, rec.n_out = 101, q.y0.size if n_y is None else n_y, passive.n_u, 0
        rec.n_lanes = n_live if n_lanes is None else n_lanes
        rec.t, rec.y, rec.u, rec.out = buf(t), buf(y), buf(u), buf(np.zeros(1))
        rec.out_index = buf(np.zeros(1, dtype=np.int64), "int64_t")
        st = ffi.new("vehicle7dof_status[]", LANES)
        code = f["simulate_lanes"](s, o, buf(np.tile(q.y0, LANES)), rec, st)
        return code, t, y, [st[i].code for i in range(LANES)]

    for n_live in (LANES, 2):
        code, t, y, codes = call(n_live=n_live)
        assert code == 0 and codes == [0] * LANES and t[-1] == pytest.approx(0.1)
        block = 101 * q.y0.size
        assert not np.any(y[:n_live * block] == 7.0) and np.all(y[n_live * block:] == 7.0)
    for bad, expected in ((dict(lanes=LANES - 1), 7), (dict(n_y=3), 7), (dict(n_p=2), 7), (dict(isa=5), 1),
                          (dict(n_live=0), 7), (dict(n_live=LANES + 1), 7),
                          (dict(n_live=2, n_lanes=3), 7)):    # a record sized for more runs than the lanes
        code, t, y, codes = call(**bad)
        assert code == expected and codes == [expected] * LANES, bad
        assert np.all(t == 7.0) and np.all(y == 7.0), bad                   # nothing written


def test_a_run_whose_step_is_unstable_is_refused_alone_with_the_scalar_message(passive):
    """One run with a tyre so stiff that 2 ms is outside RK4's region: its ParameterError, the others run."""
    params = [passive.parameter_vector() for _ in range(4)]
    params[2][passive.parameter_names.index("k_t")] *= 2000.0
    problems = _problems(passive, [SlantedBump(height=0.05)] * 4, 0.5, 2e-3, params)
    results = run_lanes(problems)
    with pytest.raises(ParameterError, match="outside the stability region") as scalar_error:
        problems[2].method.check_step(problems[2])
    assert isinstance(results[2], ParameterError) and str(results[2]) == str(scalar_error.value)
    for i in (0, 1, 3):
        _agree(passive.run_loop(problems[i]), results[i])


def _no_trig(name="no_trig"):
    """A quarter car with an on/off damper and a sqrt spring, no sine or cosine: the kernel's arithmetic alone."""
    cat = Catalogue(name, [ParameterSpec("k", 20.0, "N/m", "positive", "spring"),
                           ParameterSpec("c_hi", 3.0, "N s/m", "positive", "damping on"),
                           ParameterSpec("c_lo", 0.5, "N s/m", "positive", "damping off"),
                           ParameterSpec("kt", 200.0, "N/m", "positive", "tyre")])
    x1, v1, x2, v2, zr, u, w = sp.symbols("x1 v1 x2 v2 zr u w", real=True)
    k, c_hi, c_lo, kt = (cat.symbol(n) for n in ("k", "c_hi", "c_lo", "kt"))
    rel = v1 - v2
    damp = sp.Piecewise((c_hi * rel, v1 * rel > 0), (c_lo * rel, True))
    f1 = -k * (x1 - x2) - damp + u
    f2 = k * (x1 - x2) + damp - kt * (x2 - zr) - u + sp.sqrt(1 + 100 * x2 ** 2) - 1
    return Model(name, (x1, v1, x2, v2, zr), (u,), (w,), [v1, f1, v2, f2, w], cat,
                 outputs={"damp": damp, "defl": x1 - x2})


@pytest.mark.parametrize("method", ["rk4", "kutta-merson"])
def test_without_trigonometry_every_lane_is_the_scalar_loop_bit_for_bit(tmp_path, monkeypatch, method):
    """The kernel's claim in full: the scalar loop's operations in its order, on every instruction set."""
    from modelgen.linear.controllers import LinearController
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    m = modelgen.load(_no_trig(), verbose=False)
    rng = np.random.default_rng(11)
    controllers = [LinearController(M=rng.normal(0, 1, (2, 5)), Dc=rng.normal(0, 0.5, (1, 2)),
                                    Ac=-np.eye(2) * rng.uniform(5, 10) + rng.normal(0, 0.3, (2, 2)),
                                    Bc=rng.normal(0, 1, (2, 2)), Cc=rng.normal(0, 0.5, (1, 2))) for _ in range(6)]
    params = [{"k": rng.uniform(15, 25), "c_hi": rng.uniform(2, 4), "kt": rng.uniform(150, 250)} for _ in range(6)]
    t = np.linspace(0.0, 2.0, 81)
    roads = [SampledRoad(t, np.repeat(0.05 * rng.normal(0, 1, (1, t.size)), 4, axis=0)) for _ in range(6)]
    for record_every in (1, 7):
        problems = _problems(m, roads, 2.0, 2e-3, params, method=method, controllers=controllers,
                             record_every=record_every)
        levels = [isa for isa, code in ISAS.items() if code <= ISAS[best_isa(m)]]
        for isa in levels:
            for q, r in zip(problems, run_lanes(problems, isa=isa)):
                ref = m.run_loop(q)
                assert np.array_equal(ref.t, r.t)
                for table in ("states", "outputs"):
                    for name, v in getattr(ref, table).items():
                        assert np.array_equal(v, getattr(r, table)[name]), (isa, record_every, table, name)


def test_small_groups_run_alone(passive):
    from modelgen.simulation.lanes import MIN_LANES, lane_groups
    road, step = SlantedBump(height=0.05), Step(height=0.05)
    problems = _problems(passive, [road] * 10 + [step] * 3, 0.2, 1e-3, [None] * 13)
    assert MIN_LANES == 3
    assert lane_groups(problems) == [list(range(8)), [10, 11, 12], [8], [9]]      # the large first
    many = _problems(passive, [road] * 41, 0.2, 1e-3, [None] * 41)
    assert lane_groups(many, per_call=32) == [list(range(32)), list(range(32, 40)), [40]]   # no block of 1
    assert lane_groups(many, per_call=LANES * MAX_BLOCKS + 5)[0] == list(range(LANES * MAX_BLOCKS))
    results = simulate_batch(passive, [road] * 10 + [step] * 3, 0.2, dt=1e-3)
    assert [r.info.get("lanes") for r in results] == [8] * 8 + [None] * 2 + [3] * 3


def _finish_times(sizes, speeds):
    """Each thread's end when threads of these speeds take calls of these sizes in order, the first free first."""
    ends = [0.0] * len(speeds)
    for size in sizes:
        t = min(range(len(ends)), key=lambda i: ends[i])
        ends[t] += -(-size // LANES) / speeds[t]         # a call costs its blocks
    return ends


@pytest.mark.parametrize("n", [1, 2, 7, 8, 13, 34, 40, 100, 128, 256, 1000])
@pytest.mark.parametrize("threads", [None, 1, 2, 3, 4])
def test_call_sizes_cover_the_runs_in_whole_blocks_and_shrink(n, threads):
    from modelgen.simulation.lanes import call_sizes
    most = LANES * MAX_BLOCKS
    sizes = call_sizes(n, most, threads)
    assert sum(sizes) == n and all(0 < s <= most for s in sizes)
    assert all(s % LANES == 0 for s in sizes[:-1])             # whole blocks but the last
    assert sizes == sorted(sizes, reverse=True)               # the big calls first
    if threads in (None, 1):
        assert sizes[:-1] == [most] * (len(sizes) - 1)          # one thread: the fewest calls
    else:
        # threads that take the calls in order end within a block of each other (equal speeds), and within a
        # block of the ideal when one runs 1.5 times as fast as the other
        ends = _finish_times(sizes, [1.0] * threads)
        if n >= LANES * threads:
            assert max(ends) - min(ends) <= 1 + 1e-12
        if threads == 2:
            blocks = sum(-(-s // LANES) for s in sizes)
            assert max(_finish_times(sizes, [1.5, 1.0])) <= blocks / 2.5 + 1 + 1e-12


def test_call_sizes_refuse_what_is_not_a_count():
    from modelgen.simulation.lanes import call_sizes
    for n, most in ((-1, 32), (2.5, 32), (True, 32), (5, 0), (5, -8), (5, 1.5)):
        with pytest.raises(ParameterError):
            call_sizes(n, most, 2)
    assert call_sizes(0, 32, 2) == []
    assert call_sizes(100, 20, 2) == [16, 16, 16, 16, 16, 8, 8, 4]        # at most 20: whole blocks of 16


def test_guided_groups_end_with_single_blocks(passive):
    from modelgen.simulation.lanes import lane_groups
    road = SlantedBump(height=0.05)
    many = _problems(passive, [road] * 64, 0.2, 1e-3, [None] * 64)
    assert [len(g) for g in lane_groups(many, per_call=32, threads=2)] == [32, 16, 8, 8]
    assert [len(g) for g in lane_groups(many, per_call=32)] == [32, 32]
    assert sorted(i for g in lane_groups(many, per_call=32, threads=2) for i in g) == list(range(64))
    # two keys: the large calls of both before the small ones of either
    mixed = _problems(passive, [road, Step(height=0.05)] * 32, 0.2, 1e-3, [None] * 64)
    assert [len(g) for g in lane_groups(mixed, per_call=32, threads=2)] == [16, 16, 8, 8, 8, 8]


def test_a_model_without_disturbance_inputs_runs_alone_and_in_the_kernel(tmp_path, monkeypatch):
    """x'' = -k x from x = 1: cos(sqrt(k) t), with road=None (no inputs at all) on both loops."""
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    cat = Catalogue("osc", [ParameterSpec("k", 4.0, "1/s2", "positive", "stiffness")])
    x, v = sp.symbols("x v", real=True)
    m = modelgen.load(Model("osc", (x, v), (), (), [v, -cat.symbol("k") * x], cat), verbose=False)
    ks = [1.0, 4.0, 9.0, 16.0]
    single = modelgen.simulate(m, None, 1.0, dt=1e-3, x0=[1.0, 0.0])
    assert single["x"][-1] == pytest.approx(np.cos(2.0), rel=1e-11)
    problems = _problems(m, [None] * 4, 1.0, 1e-3, [{"k": k} for k in ks], x0=[1.0, 0.0])
    for k, r in zip(ks, run_lanes(problems)):
        assert r.info["lanes"] == 4
        assert np.max(np.abs(r["x"] - np.cos(np.sqrt(k) * r.t))) < 1e-9


def test_the_blocks_of_one_call_are_each_runs_scalar_run(passive):
    """19 runs in one call: blocks of 8, 8 and 3, each lane its own run's numbers, each block its own record."""
    params = _varied(passive, 19, 11)
    roads = [SlantedBump(height=h, lr_delay=0.02) for h in np.linspace(0.02, 0.07, 19)]
    problems = _problems(passive, roads, 0.4, 1e-3, params)
    results = run_lanes(problems)
    assert [r.info["lanes"] for r in results] == [8] * 16 + [3] * 3
    for q, r in zip(problems, results):
        _agree(passive.run_loop(q), r)
    assert results[0].states["z"].base is not results[8].states["z"].base


def test_the_block_calls_refuse_counts_and_sizes_they_were_not_given(passive):
    q = _problems(passive, [SlantedBump(height=0.05)], 0.1, 1e-3, [None])[0]
    ffi, f = passive._ffi, passive._f
    keep = []
    from modelgen.simulation.lanes import _system
    sys_, y0, n_blocks = _system([q] * 3, None, keep)
    opt = ffi.new("vehicle7dof_options *")
    opt.method, opt.t_end, opt.dt, opt.n_steps, opt.record_every = q.method.code, 0.1, 1e-3, q.n_steps, 1
    opt.max_steps, opt.blowup, opt.n_y0 = 10 ** 6, 1e6, q.y0.size
    flag = np.zeros(1, dtype=np.int32)
    opt.stop = ffi.from_buffer("int32_t[]", flag)
    recs = ffi.new("vehicle7dof_record[]", 1)
    st = ffi.new("vehicle7dof_status[]", LANES)
    for count, n_y0 in ((0, q.y0.size), (MAX_BLOCKS + 1, q.y0.size), (-1, q.y0.size), (1, q.y0.size + 1)):
        codes = np.full(max(count, 1) + MAX_BLOCKS, 99, dtype=np.int32)
        code = f["simulate_blocks"](sys_, opt, y0, n_y0, recs, st, count, ffi.from_buffer("int32_t[]", codes))
        assert code == 7 and np.all(codes == 99), (count, n_y0)
    n = q.y0.size - 4
    re = np.full(LANES * n, 7.0)
    for count, size in ((0, n), (MAX_BLOCKS + 1, n), (1, -1)):
        codes = np.full(MAX_BLOCKS + 2, 99, dtype=np.int32)
        lane_codes = np.zeros(LANES, dtype=np.int32)
        code = f["loop_eigenvalues_blocks"](sys_, y0, q.y0.size, ffi.from_buffer("double[]", re),
                                            ffi.from_buffer("double[]", re.copy()), size, -1.0,
                                            ffi.from_buffer("int32_t[]", lane_codes), count,
                                            ffi.from_buffer("int32_t[]", codes))
        assert code == 7 and np.all(codes == 99) and np.all(re == 7.0), (count, size)


def test_a_refused_run_in_a_call_of_blocks_leaves_no_block_of_one(passive):
    """27 runs, 2 refused (a tyre 2000 times stiffer): 24 go through the kernel in whole blocks, the 25th alone."""
    params = _varied(passive, 27, 5)
    for i in (10, 20):
        params[i][passive.parameter_names.index("k_t")] *= 2000.0
    problems = _problems(passive, [SlantedBump(height=0.02, lr_delay=0.02)] * 27, 0.3, 2e-3, params)
    results = run_lanes(problems)
    assert all(isinstance(results[i], ParameterError) for i in (10, 20))
    ran = [r for i, r in enumerate(results) if i not in (10, 20)]
    assert [r.info.get("lanes") for r in ran] == [8] * 24 + [None]
    for i, r in enumerate(results):
        if i not in (10, 20):
            _agree(passive.run_loop(problems[i]), r)


def test_a_calls_results_share_their_index_and_statistics_and_equal_those_made_one_by_one():
    """Backend.result with a call's memo: the same columns, statistics and info as without it; runs with equal
    statistics share one (frozen) SimulationStats, runs with other counts get their own."""
    m = modelgen.load("vehicle7dof", verbose=False)
    q = _problems(m, [SlantedBump(height=0.05)], 0.01, 1e-3, [m.parameter_vector()])[0]
    n_rec, n, n_u, n_out = q.n_records, q.y0.size, m.n_u, q.out_index.size
    rng = np.random.default_rng(3)
    t, y, u, out = rng.random(n_rec), rng.random((n_rec, n)), rng.random((n_rec, n_u)), rng.random((n_rec, n_out))
    memo = {}
    made = [m.result(q, t, y, u, out, steps=steps, nfev=4 * steps, seconds=1e-3, lanes=8, memo=memo)
            for steps in (10, 10, 7)]
    alone = [m.result(q, t, y, u, out, steps=steps, nfev=4 * steps, seconds=1e-3, lanes=8) for steps in (10, 10, 7)]
    for a, b in zip(made, alone):
        assert a.stats == b.stats and a.info == b.info
        assert a.states.keys() == b.states.keys() and a.outputs.keys() == b.outputs.keys()
        for name in a.states:
            assert np.array_equal(a.states[name], b.states[name])
        for name in a.outputs:
            assert np.array_equal(a.outputs[name], b.outputs[name])
    assert made[0].stats is made[1].stats and made[2].stats is not made[0].stats
    assert made[2].stats.steps == 7 and made[2].stats.nfev == 28
    assert alone[0].stats is not alone[1].stats
