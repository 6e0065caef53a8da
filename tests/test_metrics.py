"""The ride measures, against hand-computed values on synthetic responses."""

import math

import numpy as np
import pytest

from modelgen.errors import ParameterError
from modelgen.thesis.metrics import (cost_integrals, improvement, peak_force, response_peak, settling_time,
                              table_entries, total_cost)
from modelgen.parameters import APPENDIX_A
from modelgen.results import SimulationResult
from modelgen.simulation.roads import Step
from modelgen.symbolic.vehicle7dof import INPUTS, REGULATOR_STATES

P = APPENDIX_A.defaults()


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
    t = np.linspace(0, 1, 11)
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
