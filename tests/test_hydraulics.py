"""The servo-valve and piston of section 5.1: symbolic linearisation against eqs 5.12-5.22, mass balance, small openings."""

import numpy as np
import pytest
import sympy as sp

from modelgen.errors import ParameterError
from modelgen.simulation import FunctionInput, numpy_model, simulate
from modelgen.symbolic import hydraulics as hy
from modelgen.symbolic.hydraulics import H, HYDRAULICS, V_0
from modelgen.thesis import ledgers

P0 = {H["p_0"]: 0}   # the thesis's sump pressure


@pytest.fixture(scope="module")
def lin():
    return hy.load_pressure_linearisation()


@pytest.fixture(scope="module")
def printed():
    return hy.thesis_coefficients()


# --------------------------------------------------------------------------- symbolic, against the thesis
def test_eq_5_15_k1_is_reproduced(lin, printed):
    assert sp.simplify(lin.k_1.xreplace(P0) - printed["k_1"]) == 0


def test_eq_5_16_k2_is_reproduced(lin, printed):
    assert sp.simplify(lin.k_2.xreplace(P0) - printed["k_2"]) == 0


def test_eq_5_17_k3_is_reproduced_when_V0_is_the_volume_of_one_chamber(lin, printed):
    assert sp.simplify(lin.k_3 - printed["k_3"].xreplace({V_0: H["V_1"]})) == 0


def test_thesis_eq_5_17_k3_is_half_the_derived_value_for_V0_equal_V1_plus_V2(lin, printed):
    """The text defines V_0 = V_1 + V_2 (before eq 5.11); then p_L' = 4 beta/V_0 (...), not 2 beta/V_0."""
    stated = printed["k_3"].xreplace({V_0: H["V_1"] + H["V_2"]}).xreplace({H["V_2"]: H["V_1"]})
    assert sp.simplify(lin.k_3 - stated) != 0
    assert sp.simplify(lin.k_3 / stated) == 2
    assert sp.simplify(lin.k_3 - 4 * H["beta"] / (2 * H["V_1"])) == 0


def test_eq_5_22_closed_form_is_one_over_k2_k3_of_the_printed_coefficients(printed):
    assert sp.simplify(printed["tau_h"] - 1 / (printed["k_2"] * printed["k_3"])) == 0


def test_derived_tau_h_is_eq_5_22_with_V0_one_chamber_and_half_of_it_with_V0_the_total(lin, printed):
    tau = lin.tau_h.xreplace(P0)
    assert sp.simplify(tau - printed["tau_h"].xreplace({V_0: H["V_1"]})) == 0
    assert sp.simplify(tau - printed["tau_h"].xreplace({V_0: 2 * H["V_1"]}) / 2) == 0


def test_eq_5_20_kv_gives_unit_steady_state_gain(lin, printed):
    """From eq 5.14 at s = 0 with y_p' = 0: F_out = A_p k_1 x / k_2, and x = k_v F_des."""
    assert sp.simplify(lin.k_v.xreplace(P0) - printed["k_v"]) == 0
    F_des = sp.Symbol("F_des")
    p_L = lin.k_1 * lin.k_v * F_des / lin.k_2
    assert sp.simplify(H["A_p"] * p_L - F_des) == 0


def test_eq_5_24_kv_gives_unit_steady_state_gain_with_the_spool_dynamics(printed):
    w = sp.Symbol("omega_n", positive=True)
    valve_dc = printed["k_v_second_order"] / w ** 2           # eq 5.23 at s = 0
    hydraulics_dc = printed["k_1"] * H["A_p"] / printed["k_2"]  # eq 5.18 at s = 0
    assert sp.simplify(valve_dc * hydraulics_dc - 1) == 0


def test_eq_5_12_is_the_taylor_expansion_of_eq_5_10_with_C_equal_c(printed):
    x, pL = sp.symbols("x p_L", real=True)
    c, ps, pL0, x0 = H["c_v"], H["p_s"], H["p_L0"], H["x_0"]
    Q_L = c * x * sp.sqrt((ps - pL) / 2)                                       # eq 5.10, C = c
    at = {x: x0, pL: pL0}
    assert sp.simplify(sp.diff(Q_L, x).subs(at) - printed["k_1"]) == 0
    assert sp.simplify(sp.diff(Q_L, pL).subs(at) + printed["k_2"]) == 0
    # in absolute variables eq 5.12 misses the constant k_2 p_L0 of the expansion
    constant = Q_L.subs(at) - printed["k_1"] * x0 + printed["k_2"] * pL0
    assert sp.simplify(constant - printed["k_2"] * pL0) == 0


def test_mean_pressure_decouples_from_load_pressure(lin):
    A = lin.A_pressure
    assert A[0, 1] == 0 and A[1, 0] == 0
    assert sp.simplify(A[0, 0] - A[1, 1]) == 0
    assert "V_1 = V_2" in " ".join(lin.assumptions)


def test_operating_point_is_steady_with_the_thesis_pressures():
    model = hy.servo_valve()
    point = model.operating_point()
    assert sp.simplify(point[hy.p_1] + point[hy.p_2] - H["p_s"] - H["p_0"]) == 0   # p_s - p_1 = p_2 - p_0
    residual = model.rhs.xreplace(point)
    assert all(sp.simplify(e) == 0 for e in residual)


# --------------------------------------------------------------------------- numeric consistency
def _independent_flows(p1, p2, x, v):
    """Eqs 5.1-5.8 written again in numpy, independently of the sympy model."""
    d = HYDRAULICS.defaults()
    x1 = x4 = max(x, 0.0)
    x2 = x3 = max(-x, 0.0)

    def q(opening, dp):
        return d["c_v"] * opening * np.sqrt(abs(dp)) * np.sign(dp)

    Q = (q(x1, d["p_s"] - p1), q(x2, p1 - d["p_0"]), q(x3, d["p_s"] - p2), q(x4, p2 - d["p_0"]))
    rates = (d["beta"] / d["V_1"] * (Q[0] - Q[1] - d["A_p"] * v), d["beta"] / d["V_2"] * (Q[2] - Q[3] + d["A_p"] * v))
    return Q, rates


@pytest.mark.parametrize("seed", range(6))
def test_model_flows_and_rates_match_an_independent_implementation(seed):
    rng = np.random.default_rng(seed)
    p1, p2 = rng.uniform(-2e6, 17e6, 2)        # includes reversed flows (p > p_s, p < p_0)
    x, v = rng.uniform(-5e-4, 5e-4), rng.uniform(-0.2, 0.2)
    model = hy.servo_valve()
    Q, rates = _independent_flows(p1, p2, x, v)
    assert np.allclose(model.evaluate_rhs(0, [p1, p2], [x], [v]), rates, rtol=1e-12, atol=1e-6)
    subs = {hy.p_1: p1, hy.p_2: p2, hy.x_v: x, hy.v_p: v, **HYDRAULICS.defaults().symbol_values()}
    model_Q = [float(model.outputs[f"Q_{i}"].xreplace(subs)) for i in range(1, 5)]
    assert np.allclose(model_Q, Q, rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("seed", range(4))
def test_symbolic_jacobian_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    p = np.array(rng.uniform(1e6, 14e6, 2))
    x, v = rng.choice([-1, 1]) * rng.uniform(1e-5, 5e-4), rng.uniform(-0.2, 0.2)
    nm = numpy_model(hy.servo_valve())
    J = nm.jacobian(0.0, p, [x], [v])
    h = 1.0
    fd = np.column_stack([(nm.rhs(0.0, p + e, [x], [v]) - nm.rhs(0.0, p - e, [x], [v])) / (2 * h) for e in np.eye(2) * h])
    assert np.allclose(J, fd, rtol=1e-6, atol=1e-9 * np.abs(J).max())


# --------------------------------------------------------------------------- the parameter set
def _ledger():
    return {e["name"]: e["value"] for e in ledgers.load("hydraulic_coefficients")["entries"]}


def test_recorded_coefficients_are_those_of_the_formulas():
    """The ledger ``hydraulic_coefficients`` against eqs 5.15-5.22 written out by hand (k_3 for one chamber)."""
    table = _ledger()
    d = HYDRAULICS.defaults()
    ps, pL0, c, x0 = d["p_s"] - d["p_0"], d["p_L0"], d["c_v"], d["x_0"]
    formulas = {"k_1": c * np.sqrt((ps - pL0) / 2), "k_2": c * x0 / (2 * np.sqrt(2 * (ps - pL0))),
                "k_3": 2 * d["beta"] / d["V_1"]}
    formulas["tau_h"] = 1 / (formulas["k_2"] * formulas["k_3"])
    formulas["k_v"] = formulas["k_2"] / (formulas["k_1"] * d["A_p"])
    formulas["tau_h_printed_total_volume"] = 2 * formulas["tau_h"]
    computed = hy.linear_coefficients()
    for name in ("k_1", "k_2", "k_3", "tau_h", "k_v"):
        assert table[name] == pytest.approx(formulas[name], rel=1e-12), name
        assert computed[name] == pytest.approx(formulas[name], rel=1e-12), name
    assert table["tau_h_printed_total_volume"] == pytest.approx(formulas["tau_h_printed_total_volume"], rel=1e-12)


def test_default_parameter_set_is_a_realistic_ride_actuator():
    d = HYDRAULICS.defaults()
    assert 10e6 <= d["p_s"] <= 20e6
    assert 1.4e9 <= d["beta"] <= 1.7e9
    assert 5e-4 <= d["A_p"] <= 20e-4
    assert 1e-4 <= d["V_1"] <= 5e-4 and d["V_1"] == d["V_2"]
    rated = 5 * d["x_0"]
    no_load = d["c_v"] * rated * np.sqrt((d["p_s"] - d["p_0"]) / 2) * 60e3        # L/min
    rated_drop = d["c_v"] * rated * np.sqrt(3.5e6) * 60e3
    assert 10 <= rated_drop <= no_load <= 60
    tau = hy.linear_coefficients()["tau_h"]
    assert 0.01 <= tau <= 0.1
    printed_total = hy.thesis_coefficients()["tau_h"].xreplace({V_0: H["V_1"] + H["V_2"]})
    assert 0.01 <= float(printed_total.xreplace(d.symbol_values())) <= 0.1


def test_no_operating_point_is_refused():
    d = HYDRAULICS.defaults()
    with pytest.raises(ParameterError, match="p_L0.*no valid operating point"):
        hy.linear_coefficients(d.replace(p_L0=15e6))
    with pytest.raises(ParameterError, match="p_L0"):
        hy.linear_coefficients(d.replace(p_L0=-16e6))
    with pytest.raises(ParameterError, match="p_s"):
        hy.linear_coefficients(d.replace(p_0=20e6))
    with pytest.raises(ParameterError, match="equal chamber volumes"):
        hy.linear_coefficients(d.replace(V_2=3e-4))
    with pytest.raises(ParameterError, match="p_L0"):
        hy.check_operating_point(d.replace(p_L0=15e6))


# --------------------------------------------------------------------------- the nonlinear simulation
def _bench(valve, velocity, t_end, dt=None, rtol=1e-9):
    """The servo-valve on its test bench (opening and piston velocity prescribed) from the design point: Radau, numpy."""
    d = HYDRAULICS.defaults()
    point = hy.servo_bench().operating_point()
    p0 = [float(point[s].xreplace(d.symbol_values())) for s in (hy.p_1, hy.p_2)]
    atol = np.concatenate([np.full(2, rtol * d["p_s"]), np.full(4, 1e-18)])
    run = simulate(hy.servo_bench(), FunctionInput(lambda t: [valve(t), velocity(t)], 2), t_end, dt=dt,
                   method="radau", backend="numpy", x0=np.concatenate([p0, np.zeros(4)]), rtol=rtol, atol=atol)
    return run, p0


def test_each_chamber_conserves_mass_to_round_off():
    """Stored fluid V_i dp_i/beta +- A_p y_p against the volume through the ports, valve and piston both reversing."""
    w = 2 * np.pi * 1.3
    r, p0 = _bench(lambda t: 2e-4 * np.sin(2 * np.pi * 3 * t), lambda t: 0.05 * np.sin(w * t), 0.5)
    d = HYDRAULICS.defaults()
    y_p = 0.05 / w * (1 - np.cos(w * r.t))          # the piston travel: the prescribed velocity integrated
    passed = max(np.abs(r[f"V_Q{i}"]).max() for i in range(1, 5))
    assert passed > 1e-6                      # fluid did move, through every port
    assert min(np.abs(r[f"V_Q{i}"]).max() for i in range(1, 5)) > 1e-7
    stored_1 = d["V_1"] / d["beta"] * (r["p_1"] - p0[0]) + d["A_p"] * y_p
    stored_2 = d["V_2"] / d["beta"] * (r["p_2"] - p0[1]) - d["A_p"] * y_p
    for stored, came_in in ((stored_1, r["V_Q1"] - r["V_Q2"]), (stored_2, r["V_Q3"] - r["V_Q4"])):
        assert np.abs(stored - came_in).max() <= 1e-12 * passed


def test_small_valve_steps_agree_with_the_first_order_linearisation():
    """Relative error of F_out against k_1 A_p/k_2 dx (1 - exp(-t/tau_h)) falls in proportion to the step."""
    d = HYDRAULICS.defaults()
    k = hy.linear_coefficients()
    v0 = float(hy.servo_valve().operating_point()[hy.v_p].xreplace(d.symbol_values()))
    t_end = 5 * k["tau_h"]
    errors = []
    for eps in (1e-2, 1e-3):
        dx = eps * d["x_0"]
        r, _ = _bench(lambda _t: d["x_0"] + dx, lambda _t: v0, t_end, dt=t_end / 100)
        t = r.t
        assert t.size == 101
        dF = r["F_out"] - r["F_out"][0]
        linear = d["A_p"] * k["k_1"] / k["k_2"] * dx * (1 - np.exp(-t / k["tau_h"]))
        errors.append(np.abs(dF - linear).max() / np.abs(linear).max())
    assert errors[1] < 0.003
    assert errors[0] / errors[1] == pytest.approx(10, rel=0.15)


def test_the_valve_commanded_vehicle_builds_whose_openings_are_its_inputs_and_outputs():
    """Its outputs x_v_a ... x_v_d are its inputs themselves: an output named like an input and equal to it is no
    clash (the review of the rule that refuses an output hiding an input)."""
    from modelgen.symbolic.hydraulics import hydraulic_vehicle
    model = hydraulic_vehicle("valve", "none")
    for corner in "abcd":
        name = f"x_v_{corner}"
        assert name in model.input_names and str(model.outputs[name]) == name
