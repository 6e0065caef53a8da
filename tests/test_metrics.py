"""The ride measures, against hand-computed values on synthetic responses."""

import math

import numpy as np
import pytest

from modelgen.errors import ParameterError
from modelgen.thesis.metrics import (PRINT_INTERVAL, cost_integrals, improvement, peak_force, printed_times,
                                     response_peak, settling_time, table_entries, total_cost)
from modelgen.parameters import APPENDIX_A
from modelgen.results import SimulationResult
from modelgen.simulation.roads import Step
from modelgen.symbolic.vehicle7dof import INPUTS, REGULATOR_STATES

P = APPENDIX_A.defaults()
trapezoid = getattr(np, "trapezoid", None) or np.trapz     # numpy 2's name, and 1's


def _result(t, **signals):
    names = [str(s) for s in REGULATOR_STATES] + [str(s) for s in INPUTS]
    outputs = {n: np.zeros_like(t) for n in names}
    for c in "abcd":
        for kind in ("F", "F_spring", "F_damp", "F_act"):
            outputs[f"{kind}_{c}"] = np.zeros_like(t)
    states = {n: np.zeros_like(t) for n in ("phi", "theta", "z")}
    for k, v in signals.items():
        (states if k in states else outputs)[k] = np.asarray(v, dtype=float) * np.ones_like(t)
    return SimulationResult(t, states, outputs)


def test_J1_to_J3_are_the_weighted_integrals_of_eq_3_25():
    t = np.linspace(0, 2, 2001)
    res = _result(t, **{"phi'": 0.1, "zd": 0.2 * t, "z3'": 0.01})
    J = cost_integrals(res, P)
    assert J["J1"] == pytest.approx(P["q_1"] * 0.01 * 2, rel=1e-12)
    assert J["J2"] == pytest.approx(P["q_2"] * 0.04 * 8 / 3, rel=1e-6)       # int (0.2 t)^2 dt over [0, 2]
    assert J["J3"] == pytest.approx(P["q_3"] * 1e-4 * 2, rel=1e-12)


def test_J4_physical_uses_the_spring_damper_and_actuator_forces():
    t = np.linspace(0, 1, 101)
    res = _result(t, F_spring_a=100.0, F_damp_b=-50.0, F_act_c=20.0, F_3=20.0)
    J = cost_integrals(res, P, j4="physical")
    assert J["J4"] == pytest.approx(P["q_4"] * 1e4 + P["q_5"] * 2500 + P["q_6"] * 400, rel=1e-12)


def test_J4_cost_uses_the_regulator_terms_of_eq_3_25():
    # Only z1' non-zero: the spring term of corner a is k_f z1', and q3 sees it too.
    t = np.linspace(0, 1, 11)
    res = _result(t, **{"z1'": 0.01})
    J = cost_integrals(res, P, j4="cost")
    assert J["J4"] == pytest.approx(P["q_4"] * (P["k_f"] * 0.01) ** 2, rel=1e-12)


def test_peak_force_definitions():
    t = np.linspace(0, 1, 5)
    res = _result(t, F_a=[0, 300, -500, 0, 0], F_c=[0, 300, 400, 0, 0])
    assert peak_force(res, "corner") == 500
    assert peak_force(res, "total") == 600
    with pytest.raises(ParameterError, match="peak force definition 'max'"):
        peak_force(res, "max")
    with pytest.raises(ParameterError, match="J4 definition 'x'"):
        cost_integrals(res, P, j4="x")


def test_table_entries_and_total():
    t = np.linspace(0, 1, 501)          # every 2 ms: the printed times (every 20 ms) are among the samples
    e = table_entries(_result(t, F_a=10.0, **{"z'": 0.1}), P)
    assert set(e) == {"peak_force", "J1", "J2", "J3", "J4"}
    assert total_cost(e) == pytest.approx(e["J1"] + e["J2"] + e["J3"] + e["J4"])
    assert improvement(2.0, 0.5) == 75.0


def test_settling_time_of_a_decaying_exponential():
    t = np.linspace(0, 10, 10001)
    res = _result(t, z=np.exp(-t))
    assert settling_time(res, "bounce", _Flat(), 0.05) == pytest.approx(math.log(20), abs=2e-3)
    assert settling_time(res, "bounce", _Flat(), 1e-6) == math.inf
    assert response_peak(res, "bounce", _Flat()) == pytest.approx(1.0)


def test_step_overshoot_is_measured_from_the_final_height():
    t = np.linspace(0, 5, 5001)
    road = Step(height=0.05)
    z = 0.05 * (1 - np.exp(-t) * np.cos(3 * t))
    res = _result(t, z=z)
    assert response_peak(res, "bounce", road, overshoot=True) == pytest.approx(np.max(z) - 0.05)
    with pytest.raises(ParameterError, match="unknown motion 'yaw'"):
        response_peak(res, "yaw", road)


class _Flat:
    arrival = np.zeros(4)

    def heights(self, t):
        return np.zeros((4,) + np.shape(t))


def test_peak_read_from_the_printout_misses_a_spike_between_printed_lines():
    t = np.arange(0, 1001) * 0.001                     # 1 ms records
    force = np.where(np.abs(t - 0.505) < 0.004, 900.0, 100.0 * np.sin(np.pi * t))   # a spike from 0.502 to 0.508 s
    res = _result(t, F_b=force)
    assert peak_force(res) == 900.0                                       # dense: every record
    assert peak_force(res, print_interval=0.02) == pytest.approx(100.0)   # 0.50 s is the nearest printed line
    assert table_entries(res, P)["peak_force"] == peak_force(res, print_interval=PRINT_INTERVAL)
    assert table_entries(res, P, print_interval=None)["peak_force"] == 900.0


def test_printed_times_with_an_offset_and_on_a_grid_that_lacks_them():
    t = np.arange(0, 101) * 0.002
    assert np.array_equal(t[printed_times(t, 0.02)], np.arange(0, 11) * 0.02)
    assert np.allclose(t[printed_times(t, 0.02, start=0.004)], 0.004 + np.arange(0, 10) * 0.02)
    with pytest.raises(ParameterError, match="not recorded at every multiple"):
        printed_times(np.linspace(0, 1, 11), 0.02)
    for bad in (0.0, -0.02, float("nan"), True, "0.02"):
        with pytest.raises(ParameterError, match="print_interval"):
            printed_times(t, bad)
    with pytest.raises(ParameterError, match="start"):
        printed_times(t, 0.02, start=-0.002)


def _random_result(t, seed=0):
    rng = np.random.default_rng(seed)
    res = _result(t)
    for columns in (res.states, res.outputs):
        for name in columns:
            columns[name] = rng.standard_normal(t.size)
    return res


def test_the_integrals_are_numpys_trapezoid_rule_of_each_integrand_and_J4_its_closed_form():
    from modelgen.thesis.metrics import cost_integrands
    t = np.cumsum(np.random.default_rng(1).uniform(0.001, 0.003, 501))      # an uneven grid
    res = _random_result(t)
    for j4 in ("physical", "cost"):
        got = cost_integrals(res, P, j4=j4)
        integrands = cost_integrands(res, P, j4=j4)
        assert list(got) == ["J1", "J2", "J3", "J4"]
        assert got == {g: float(trapezoid(v, t)) for g, v in integrands.items()}   # the same bits
    # a compiled run's columns are strided views of its record: the same numbers from them
    record = np.column_stack([res[n] for n in list(res.states) + list(res.outputs)])
    names = list(res.states) + list(res.outputs)
    strided = SimulationResult(t, {n: record[:, names.index(n)] for n in res.states},
                               {n: record[:, names.index(n)] for n in res.outputs})
    assert not strided["F_a"].flags.c_contiguous
    assert cost_integrals(strided, P) == cost_integrals(res, P)
    # J4 by its definition, corner by corner (eq 3.29 with Appendix C's forces)
    j4 = sum(P["q_4"] * res[f"F_spring_{c}"] ** 2 + P["q_5"] * res[f"F_damp_{c}"] ** 2
             + P["q_6"] * res[f"F_act_{c}"] ** 2 for c in "abcd")
    assert cost_integrals(res, P)["J4"] == pytest.approx(float(trapezoid(j4, t)), rel=1e-13)


def test_a_mapping_of_the_values_gives_what_the_parameter_set_gives():
    from modelgen.thesis.sweep_metrics import thesis_measures
    t = np.linspace(0, 1, 501)
    res = _random_result(t, seed=2)
    params = P.replace(k_f=P["k_f"] * 1.1, q_4=P["q_4"] * 3)
    as_dict = {name: params[name] for name in APPENDIX_A}
    assert cost_integrals(res, as_dict) == cost_integrals(res, params)
    assert thesis_measures(res, {**as_dict, "extra": 1.0}) == table_entries(res, params)


def test_the_printed_samples_of_one_grid_are_not_taken_for_another_of_the_same_ends():
    t = np.linspace(0, 1, 51)                   # every 0.02 s
    signal = np.zeros_like(t)
    signal[10] = 7.0                            # at 0.2 s, a printed time
    assert peak_force(_result(t, F_a=signal), print_interval=0.02) == 7.0
    moved = t.copy()
    moved[1:-1] += 0.005                        # same size and ends; the printed times are gone
    with pytest.raises(ParameterError, match="not recorded at every multiple"):
        peak_force(_result(moved, F_a=signal), print_interval=0.02)
    assert peak_force(_result(t, F_a=signal), print_interval=0.02) == 7.0


def test_a_mapping_that_lacks_a_parameter_is_refused_by_name():
    t = np.linspace(0, 1, 11)
    values = {name: P[name] for name in APPENDIX_A if name not in ("k_f", "q_4")}
    with pytest.raises(ParameterError, match="lacks the Appendix A parameter\\(s\\) 'k_f', 'q_4'"):
        cost_integrals(_result(t), values)
