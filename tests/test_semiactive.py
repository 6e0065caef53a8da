"""The semi-active vehicles 5-8: the damper laws, the choice of c_low, switching against step halving, backends."""

from __future__ import annotations

import numpy as np
import pytest

from _codegen_support import HAVE_COMPILER
from modelgen.errors import ParameterError
from modelgen.thesis.metrics import QUANTITIES, table_entries, total_cost, improvement
from modelgen.parameters import APPENDIX_A
from modelgen.thesis.roadfit import road_case
from modelgen.symbolic.semiactive import ACTIVE_DAMPER_LAWS, C_LOW, C_LOW_SENSITIVITY
from modelgen.simulation.simulate import simulate
from modelgen.thesis.study import ACTIVE_DAMPER_ALTERNATIVES, tolerance
from modelgen.thesis.vehicles import SEMIACTIVE_DT, semiactive_vehicle, vehicle
from modelgen.thesis import transcription as thesis

pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")]
PA = APPENDIX_A.defaults()


def _entries(v, kind, dt=SEMIACTIVE_DT, **options):
    case = road_case(kind)
    return table_entries(v.simulate(case.road, case.t_end, dt=dt, **options), PA)


def test_semiactive_vehicles_are_refused_by_vehicle_and_unknown_ones_by_semiactive_vehicle():
    with pytest.raises(ParameterError, match="vehicle 5 is semi-active.*semiactive_vehicle"):
        vehicle(5)
    for bad in (4, 9, True, "5"):
        with pytest.raises(ParameterError, match="unknown semi-active vehicle"):
            semiactive_vehicle(bad)
    with pytest.raises(ParameterError, match="unknown gain source"):
        semiactive_vehicle(8, gains="printed")


def test_vehicles_6_and_7_double_the_damping_and_only_8_has_a_controller():
    for n in (5, 6, 7, 8):
        v = semiactive_vehicle(n)
        factor = 2 if n in (6, 7) else 1
        assert v.params["c_f"] == factor * PA["c_f"] and v.params["c_r"] == factor * PA["c_r"]
        assert (v.controller is not None) == (n == 8)
    assert semiactive_vehicle(5).params["c_low"] == semiactive_vehicle(7).params["c_low"] == 0.0
    assert C_LOW.value == 35.0                          # the model's own default, the code generator's


def test_onoff_law_is_eq_6_3_on_the_simulated_trajectory():
    """On exactly when the passive force would take power from the chassis (F rate * corner rate < 0)."""
    v = semiactive_vehicle(5).params.replace(c_low=20.0)
    case = road_case("step")
    res = simulate("vehicle7dof_onoff", case.road, 1.0, dt=SEMIACTIVE_DT, backend="c", params=v)
    for lab, c in (("a", PA["c_f"]), ("b", PA["c_r"])):
        rate = -res[f"defl_rate_{lab}"]                   # wheel rate minus corner rate
        on = rate * res[f"zd_{lab}"] < 0
        assert on.any() and (~on).any()
        np.testing.assert_allclose(res[f"F_damp_{lab}"], np.where(on, c, 20.0) * rate, rtol=1e-12, atol=1e-9)


def test_active_damper_follows_the_desired_force_only_when_the_damper_can_give_it():
    v = semiactive_vehicle(8)
    case = road_case("bump")
    res = v.simulate(case.road, 1.5)
    for lab, c in (("a", PA["c_f"]), ("d", PA["c_r"])):
        rate = -res[f"defl_rate_{lab}"]
        des, act = res[f"F_des_{lab}"], res[f"F_act_{lab}"]
        can = des * rate > 0
        assert can.mean() > 0.1 and (~can).mean() > 0.1
        np.testing.assert_allclose(act, np.where(can, des, 0.0), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(res[f"F_damp_{lab}"], c * rate, rtol=1e-12, atol=1e-9)   # passive kept
        assert np.all(act * rate >= 0)                     # it only ever absorbs energy


@pytest.mark.parametrize("number", [5, 8])
def test_numpy_backend_agrees_with_the_compiled_one(number):
    v = semiactive_vehicle(number)
    case = road_case("bump")
    a = v.simulate(case.road, 0.4, backend="c")
    b = v.simulate(case.road, 0.4, backend="numpy")
    assert a.stats.backend == "c" and b.stats.backend == "numpy"
    for name in ("z", "phi", "theta", "z1", "F_a", "F_d"):
        scale = np.abs(b[name]).max()
        assert np.max(np.abs(a[name] - b[name])) <= 1e-9 * scale, name


def test_c_low_sensitivity_is_as_documented():
    """``C_LOW_SENSITIVITY``: percent change of the table entries from c_low = 0, RK4 at 1 ms, within 0.5 points."""
    for (number, kind, q), changes in C_LOW_SENSITIVITY.items():
        v = semiactive_vehicle(number)
        base = _entries(v, kind, 0.001)[q]
        for c_low, percent in changes.items():
            case = road_case(kind)
            res = simulate(v.model, case.road, case.t_end, dt=0.001, backend="c", params=v.params.replace(c_low=c_low))
            ours = 100 * (table_entries(res, PA)[q] / base - 1)
            assert ours == pytest.approx(percent, abs=0.5), (number, kind, q, c_low)


def test_c_low_zero_matches_vehicle_5_and_the_old_assumption_does_not():
    """Vehicle 5's ten entries are within 1.6% at c_low = 0; at 35 N s/m the step's J2 and J3 leave the tolerance."""
    v = semiactive_vehicle(5)
    for kind, table in (("bump", "6.1"), ("step", "6.2")):
        printed = thesis.TABLES[table]["values"][5]
        ours = _entries(v, kind)
        for q in QUANTITIES:
            assert abs(ours[q] / printed[q] - 1) < 0.02, (kind, q)
    case = road_case("step")
    res = simulate(v.model, case.road, case.t_end, dt=SEMIACTIVE_DT, backend="c", params=v.params.replace(c_low=35.0))
    e = table_entries(res, PA)
    printed = thesis.TABLES["6.2"]["values"][5]
    assert abs(e["J2"] - printed["J2"]) > tolerance(printed["J2"], 4)
    assert abs(e["J3"] - printed["J3"]) > tolerance(printed["J3"], 4)


@pytest.mark.parametrize("number", [5, 6, 7, 8])
def test_table_entries_do_not_change_when_the_step_is_halved(number):
    """Stated tolerance: every entry of Tables 6.1-6.6 within 0.5% between dt = 0.5 ms and 0.25 ms (measured: 0.2%).

    The switching laws are evaluated at every RK4 stage; the trajectory chatters along the
    switching surface, so the error does not fall as h^4, but it is small at this step.
    """
    v = semiactive_vehicle(number)
    for kind in ("bump", "step"):
        a = _entries(v, kind, SEMIACTIVE_DT)
        b = _entries(v, kind, SEMIACTIVE_DT / 2)
        for q in QUANTITIES:
            assert abs(a[q] / b[q] - 1) < 0.005, (kind, q, a[q], b[q])


def test_the_text_s_2_ms_step_is_not_enough_for_the_switching_or_the_observer():
    """At 2 ms vehicle 7's step J4 moves by about 2% against 0.25 ms, and vehicle 8's observer makes RK4 diverge."""
    from modelgen.errors import SimulationError
    v7 = semiactive_vehicle(7)
    assert abs(_entries(v7, "step", 0.002)["J4"] / _entries(v7, "step", 0.00025)["J4"] - 1) > 0.01
    with pytest.raises(SimulationError, match="blew up"):
        _entries(semiactive_vehicle(8), "step", 0.002)


def test_active_damper_readings_against_tables_6_5_and_6_6():
    """``ACTIVE_DAMPER_ALTERNATIVES``: misses of the ten value entries and chapter 7's percentage, re-run at 1 ms."""
    v8 = semiactive_vehicle(8)
    base = total_cost(table_entries(simulate("vehicle7dof", road_case("bump").road, road_case("bump").t_end, dt=0.001,
                                             backend="c", params=PA), PA))
    for (source, law), (misses, ch7) in ACTIVE_DAMPER_ALTERNATIVES.items():
        parallel, target = ACTIVE_DAMPER_LAWS[law]
        params = v8.params.replace(ad_parallel=parallel, ad_passive_target=target)
        controller = vehicle(source, "thesis").controller
        n_miss, cost = 0, None
        for kind, table in (("bump", "6.5"), ("step", "6.6")):
            case = road_case(kind)
            res = simulate(v8.model, case.road, case.t_end, dt=0.001, backend="c", params=params, controller=controller)
            e = table_entries(res, PA)
            printed = thesis.TABLES[table]["values"][8]
            n_miss += sum(abs(e[q] / printed[q] - 1) > 0.05 for q in QUANTITIES)
            cost = total_cost(e) if kind == "bump" else cost
        assert n_miss == misses, (source, law)
        assert improvement(base, cost) == pytest.approx(ch7, abs=0.2), (source, law)
    assert v8.params["ad_parallel"] == 1.0 and v8.params["ad_passive_target"] == 0.0
    assert min(ACTIVE_DAMPER_ALTERNATIVES.values())[0] == ACTIVE_DAMPER_ALTERNATIVES[(4, "parallel")][0] == 0
