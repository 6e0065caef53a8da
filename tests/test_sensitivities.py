"""Forward sensitivities of the generated loop against central differences of the compiled simulation."""

import numpy as np
import pytest

import modelgen
from _codegen_support import needs_compiler
from modelgen.errors import ParameterError
from modelgen.parameters import APPENDIX_A
from modelgen.simulation.objectives import QuadraticIntegral, trapezoid_weights
from modelgen.simulation.sweep import Reduction
from modelgen.symbolic.hydraulics import hydraulic_vehicle
from modelgen.symbolic.semiactive import onoff_vehicle
from modelgen.thesis.hydraulic import widen
from modelgen.thesis.roadfit import road_case
from modelgen.thesis.vehicles import vehicle

BUMP = road_case("bump").road
OUTS = ("F_a", "z'", "F_spring_b")


def _central(model, p, name, h, **kw):
    plus = modelgen.simulate(model, params=p.replace(**{name: p[name] + h}), **kw)
    minus = modelgen.simulate(model, params=p.replace(**{name: p[name] - h}), **kw)
    return plus, minus


def _relative(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


def _check(model, p, names, signals, **kw):
    res = modelgen.simulate(model, params=p, sensitivities=names, **kw)
    for name in names:
        h = 1e-4 * abs(p[name])
        plus, minus = _central(model, p, name, h, **kw)
        for s in signals:
            fd = (plus[s] - minus[s]) / (2 * h)
            assert np.max(np.abs(fd)) > 0, (name, s)
            assert _relative(res.sensitivities[name][s], fd) < 1e-6, (name, s)
    return res


def _random_point(rng, catalogue, names):
    return catalogue.defaults().replace(**{n: catalogue[n].value * rng.uniform(0.7, 1.3) for n in names})


def test_passive_vehicle_matches_central_differences_at_random_points():
    rng = np.random.default_rng(16)
    for _ in range(2):
        p = _random_point(rng, APPENDIX_A, ("k_f", "c_f", "c_r", "M_s", "k_t"))
        res = _check("vehicle7dof", p, ("k_f", "c_r"), ("z", "phid", "theta", "z1d") + OUTS, road=BUMP,
                     t_end=1.5, dt=0.002, outputs=OUTS)
    # the passive car has no control force: its sensitivity is zero; the states are the plain run's up to
    # rounding (the augmented right-hand side's common subexpressions are shared with the sensitivities',
    # so its operations are ordered differently)
    assert not np.any(res.sensitivities["k_f"]["F_1"])
    plain = modelgen.simulate("vehicle7dof", BUMP, 1.5, dt=0.002, params=p, outputs=OUTS)
    for s in ("z", "phid", "F_a"):
        np.testing.assert_allclose(res[s], plain[s], rtol=0, atol=1e-12 * np.max(np.abs(plain[s])))


def test_observer_vehicle_with_the_controller_in_the_loop():
    v = vehicle(4)
    rng = np.random.default_rng(4)
    p = _random_point(rng, APPENDIX_A, ("k_f", "c_f", "k_r"))
    # the gains stay those designed for Appendix A: the central difference holds them fixed too
    res = _check("vehicle7dof", p, ("c_f", "k_r"), ("z", "phid", "F_1", "F_4", "zd_hat", "z1'_hat") + OUTS,
                 road=BUMP, t_end=1.5, dt=0.001, outputs=OUTS, controller=v.controller)
    assert "controller_gains" in res.info and "fixed" in res.info["controller_gains"]
    assert set(res.sensitivities["c_f"].states) == set(res.states)


def test_hydraulic_vehicle_on_rk4_where_it_is_stable():
    m = hydraulic_vehicle()
    p = m.catalogue.defaults()
    c = widen(vehicle(4).controller, len(m.states))
    # rk4 is stable for the hydraulic loop at 1 ms (the stability check refuses 2 ms)
    with pytest.raises(ParameterError, match="stability region"):
        modelgen.simulate("vehicle7dof_hydraulic", BUMP, 0.5, dt=0.002, controller=c, x0=m.rest_state(p))
    _check("vehicle7dof_hydraulic", p, ("k_f", "c_f"), ("z", "phid", "p_1a", "F_out_a", "z'"), road=BUMP,
           t_end=0.5, dt=0.001, outputs=("F_out_a", "z'"), controller=c, x0=m.rest_state(p))


def test_onoff_damper_sensitivities_are_those_of_the_discrete_run_with_its_switches_held():
    """What holds across the on/off damper's switches: the fixed-step loop evaluates the switching law at every
    stage, so its solution is smooth in the parameters while no stage's switch flips, and the sensitivities
    (branch by branch, no jump terms) are its exact derivatives; a central difference small enough to flip no
    stage agrees with them through every switch of the run. Not claimed (and not tested): the derivative of the
    continuous flow, which has a jump term wherever a switching time moves, nor one where a stage flips."""
    cat = onoff_vehicle().catalogue
    rng = np.random.default_rng(5)
    outs = ("F_damp_a", "defl_rate_a", "z'")
    kw = dict(road=BUMP, t_end=1.0, dt=0.0005, outputs=outs)
    for c_low in (0.0, 35.0):
        p = _random_point(rng, cat, ("k_f", "c_f", "c_r")).replace(c_low=c_low)
        res = modelgen.simulate("vehicle7dof_onoff", params=p, sensitivities=("k_f", "c_f"), **kw)
        # the front-left damper does switch during the run: on (c_f) and off (c_low) samples both occur
        rate, force = np.asarray(res["defl_rate_a"]), np.asarray(res["F_damp_a"])
        moving = np.abs(rate) > 1e-6
        ratio = np.abs(force[moving] / rate[moving])
        assert np.any(np.isclose(ratio, p["c_f"])) and np.any(np.isclose(ratio, c_low, atol=1e-9))
        for name in ("k_f", "c_f"):
            h = 1e-6 * p[name]
            plus, minus = _central("vehicle7dof_onoff", p, name, h, **kw)
            for s in ("z", "phid", "z'", "F_damp_a"):
                fd = (plus[s] - minus[s]) / (2 * h)
                assert _relative(res.sensitivities[name][s], fd) < 1e-6, (c_low, name, s)


def test_quadratic_integral_gradient_is_the_derivative_of_its_quadrature():
    p = APPENDIX_A.defaults()
    kw = dict(road=BUMP, t_end=1.5, dt=0.002, outputs=("z'", "F_spring_a"))
    # weights that make the three terms of one size, so that the central difference of the sum keeps its digits
    metric = QuadraticIntegral("J", [("q_1", "z'"), (1e-9, "F_spring_a"), (1e-3, "zd")])
    res = modelgen.simulate("vehicle7dof", params=p, sensitivities=("c_f", "q_1"), **kw)
    grad = metric.gradient(res, p)
    for name in ("c_f", "q_1"):
        h = 1e-4 * p[name]
        plus, minus = _central("vehicle7dof", p, name, h, **kw)
        fd = (metric.value(plus, p.replace(**{name: p[name] + h}))
              - metric.value(minus, p.replace(**{name: p[name] - h}))) / (2 * h)
        assert grad[name] == pytest.approx(fd, rel=1e-6)
    c = trapezoid_weights(res.t)
    assert c @ np.asarray(res["zd"]) ** 2 == pytest.approx(np.trapezoid(np.asarray(res["zd"]) ** 2, res.t), rel=1e-12)


def test_batch_runs_carry_sensitivities():
    sets = [APPENDIX_A.defaults().replace(c_f=c) for c in (600.0, 900.0)]
    out = modelgen.simulate_batch("vehicle7dof", BUMP, 1.0, dt=0.002, params=sets, sensitivities=("c_f",),
                                  outputs=("F_a",))
    for r, p in zip(out, sets):
        one = modelgen.simulate("vehicle7dof", BUMP, 1.0, dt=0.002, params=p, sensitivities=("c_f",),
                                outputs=("F_a",))
        np.testing.assert_array_equal(r.sensitivities["c_f"]["F_a"], one.sensitivities["c_f"]["F_a"])
    for kwargs, match in (({"sensitivities": ("c_z",)}, "unknown parameter 'c_z'"),
                          ({"sensitivities": ("c_f",), "method": "radau"}, "fixed-step")):
        with pytest.raises(ParameterError, match=match):
            modelgen.simulate_batch("vehicle7dof", BUMP, 1.0, dt=0.002, params=sets, **kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"sensitivities": ("k_q",)}, "unknown parameter 'k_q'"),
    ({"sensitivities": ()}, "is empty"),
    ({"sensitivities": ("k_f", "k_f")}, "twice"),
    ({"sensitivities": ("k_f",), "method": "radau"}, "fixed-step"),
    ({"sensitivities": ("k_f",), "method": "kutta-merson-adaptive"}, "fixed-step"),
    ({"sensitivities": ("k_f",), "outputs": ("F_zz",)}, "unknown outputs"),
])
def test_bad_sensitivity_requests_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        modelgen.simulate("vehicle7dof", BUMP, 1.0, dt=0.002, **kwargs)


def test_a_sweep_can_ask_for_sensitivities():
    grid = {"c_f": [500.0, 900.0]}
    # The metric reads a state's sensitivity; it declares the one output it has the runs record (F_a), so the
    # sweep's sensitivity model is test_batch_runs_carry_sensitivities' (c_f, d[F_a]/d[c_f]), not one with the
    # derivatives of all 40 outputs built for this test alone.
    metric = Reduction(("dz_dcf_end",), lambda r: float(r.sensitivities["c_f"]["z"][-1]), outputs=("F_a",))
    table = modelgen.sweep("vehicle7dof", BUMP, 1.0, dt=0.002, params=grid, sensitivities=("c_f",),
                           metrics={"dz_dcf_end": metric}, progress=False)
    for c, got in zip(grid["c_f"], table["dz_dcf_end"]):
        one = modelgen.simulate("vehicle7dof", BUMP, 1.0, dt=0.002, params={"c_f": c}, sensitivities=("c_f",),
                                outputs=("F_a",))
        assert got == one.sensitivities["c_f"]["z"][-1]
    x0 = np.zeros(18)
    x0[4] = 0.02                                  # the body 2 cm up at t = 0: every run of the sweep
    lifted = modelgen.sweep("vehicle7dof", BUMP, 1.0, dt=0.002, params=grid, sensitivities=("c_f",), x0=x0,
                            metrics={"dz_dcf_end": metric}, progress=False)
    for c, got, at_rest in zip(grid["c_f"], lifted["dz_dcf_end"], table["dz_dcf_end"]):
        one = modelgen.simulate("vehicle7dof", BUMP, 1.0, dt=0.002, params={"c_f": c}, sensitivities=("c_f",),
                                outputs=("F_a",), x0=x0)
        assert got == one.sensitivities["c_f"]["z"][-1] and got != at_rest
    with pytest.raises(ParameterError, match="unknown parameter 'c_z'"):
        modelgen.sweep("vehicle7dof", BUMP, 1.0, dt=0.002, params=grid, sensitivities=("c_z",),
                       metrics={"x": lambda r: 0.0}, progress=False)


def test_a_designed_controller_s_dependence_on_the_parameters_enters_the_sensitivities():
    """An LQR designed from k_s and m_s: sensitivities of runs re-designed at p +- h, and unlike held gains."""
    model = modelgen.quarter_car()
    cat = model.catalogue
    Q = {"z_s": 1e4, "z_sd": 1e2, "z_u": 1e3}

    lin = model.linearise()

    def design(ps):
        # the four vehicle states (the road height z_r no input reaches): no road feedback, as vehicle 3
        A, B = lin.A.numeric(ps)[:4, :4], lin.B1.numeric(ps)[:4]
        gain = modelgen.lqr((A, B), np.diag([Q.get(s, 0.0) for s in lin.A.rows[:4]]), 1e-6).K
        return modelgen.LinearController.state_feedback(np.hstack([gain, np.zeros((1, 1))]))

    designed = modelgen.ControllerDesign(design, cat)
    bump = modelgen.SampledRoad(t=[0.0, 0.1, 0.3, 0.5, 3.0],
                                heights_table=np.vstack([[0.0, 0.0, 0.04, 0.0, 0.0]] * 4))
    kw = dict(road=bump, t_end=1.0, dt=1e-3, outputs=("z_sdd",) if "z_sdd" in model.outputs else ())
    p = cat.defaults()
    res = modelgen.simulate(model, controller=designed, params=p, sensitivities=("k_s", "m_s"), **kw)
    assert res.info["controller_gains"].startswith("designed")
    held = modelgen.simulate(model, controller=designed.at(p), params=p, sensitivities=("k_s", "m_s"), **kw)
    assert held.info["controller_gains"].startswith("held fixed")
    for name in ("k_s", "m_s"):
        h = 1e-4 * p[name]
        runs = [modelgen.simulate(model, controller=designed, params=p.replace(**{name: p[name] + s * h}), **kw)
                for s in (1, -1)]
        for signal in ("z_s", "z_u", "F"):
            fd = (runs[0][signal] - runs[1][signal]) / (2 * h)
            assert _relative(res.sensitivities[name][signal], fd) < 1e-6, (name, signal)
            # holding the gains gives another derivative: the test sees the design's dependence
            assert _relative(held.sensitivities[name][signal], fd) > 1e-3, (name, signal)
    with pytest.raises(ParameterError, match="`design` must be callable"):
        modelgen.ControllerDesign(3, cat)


def test_a_design_is_differentiated_one_sided_at_a_rule_boundary_and_refused_when_its_shape_changes():
    model = modelgen.quarter_car()
    cat = model.catalogue

    def design(ps):                       # gains that depend smoothly on c_s, defined for c_s >= 0 only
        return modelgen.LinearController.state_feedback([[ps["c_s"] ** 2 + 1.0, 2.0 * ps["c_s"], 0, 0, 0]])

    d = modelgen.ControllerDesign(design, cat)
    at_zero = d.derivative({"c_s": 0.0}, "c_s")             # c_s - h is refused by the rule: one-sided
    np.testing.assert_allclose(at_zero["Dc"], [[0.0, 2.0, 0, 0, 0]], atol=1e-9)
    inside = d.derivative({"c_s": 1000.0}, "c_s")
    np.testing.assert_allclose(inside["Dc"], [[2000.0, 2.0, 0, 0, 0]], rtol=1e-9)
    with pytest.raises(ParameterError, match="unknown parameter 'c_z'"):
        d.derivative(None, "c_z")
    with pytest.raises(ParameterError, match="`relative_step`"):
        modelgen.ControllerDesign(design, cat, relative_step=0.0)

    def changing(ps):
        n = 1 if ps["c_s"] > cat["c_s"].value else 2
        return modelgen.LinearController(M=np.ones((n, 5)), Dc=np.ones((1, n)))

    with pytest.raises(ParameterError, match="its derivative is not defined"):
        modelgen.ControllerDesign(changing, cat).derivative(None, "c_s")


@needs_compiler
def test_sensitivities_to_the_wheelbase_need_a_road_whose_rear_tyres_stay():
    """A road that leaves its wheelbase to the model moves its rear tyres with a + b, a timing the sensitivity
    equations do not carry (the sensitivity to a was 34 % off its central difference): refused; with the road's
    wheelbase given, the sensitivity to a is the central difference of the runs."""
    import dataclasses
    from modelgen.errors import ParameterError
    from modelgen.simulation import simulate
    from modelgen.thesis.roadfit import road_case

    road = road_case("bump").road
    with pytest.raises(ParameterError, match=r"`sensitivities` to 'a': the road's rear tyres follow"):
        simulate("vehicle7dof", road, 0.5, dt=1e-3, sensitivities=["a", "k_f"])
    fixed = dataclasses.replace(road, wheelbase=2.663)
    s = simulate("vehicle7dof", fixed, 0.5, dt=1e-3, sensitivities=["a"]).sensitivities["a"]["theta"]
    h = 1e-4
    up, down = (simulate("vehicle7dof", fixed, 0.5, dt=1e-3, params={"a": 0.945 + d})["theta"] for d in (h, -h))
    assert simulate("vehicle7dof", fixed, 0.5, dt=1e-3)["theta"].size == s.size
    np.testing.assert_allclose(s, (up - down) / (2 * h), rtol=1e-4, atol=1e-6 * np.abs(s).max())
