"""Issue 15's three open questions: the evidence each reading is adopted or rejected on, computed here."""

from __future__ import annotations

import numpy as np
import pytest

from _codegen_support import needs_compiler
from modelgen.errors import ParameterError
from modelgen.simulation.backends import load
from modelgen.simulation.simulate import simulate
from modelgen.symbolic.vehicle7dof import MEASUREMENTS
from modelgen.thesis import questions
from modelgen.thesis.metrics import PRINT_INTERVAL, table_entries
from modelgen.thesis.readings import compare
from modelgen.thesis.roadfit import road_case
from modelgen.thesis.study import records_from_entries, run_study, table_records
from modelgen.thesis.switching import onoff_simulation
from modelgen.thesis.vehicles import (DT, OBSERVER_MEASUREMENT, observer_measurement, semiactive_vehicle, thesis_gains,
                                      vehicle)

GAINS = "thesis"
ALL = (1, 2, 3, 4, 5, 6, 7, 8)


# --------------------------------------------------------------------------- 1: the observer's measurement
@needs_compiler
def test_the_physical_measurement_is_the_deflection_the_model_outputs():
    """``M x_tilde`` is the model's own ``defl_*``/``defl_rate_*`` (generated C) to first order at random small states."""
    d = vehicle(4, GAINS).design
    M = observer_measurement(d, "physical")
    backend = load("vehicle7dof", verbose=False)
    rng = np.random.default_rng(15)
    x = rng.normal(size=18)
    errors = []
    for scale in (1e-3, 1e-4):
        out = backend.outputs(0.0, scale * x, params=d.params)
        y = np.array([out[m] for m in MEASUREMENTS])
        errors.append(np.max(np.abs(y - M @ (scale * x))) / np.max(np.abs(M @ (scale * x))))
    assert errors[0] < 1e-2 and errors[1] < errors[0] / 5              # the rest is of second order


def test_the_two_measurements_differ_in_the_road_height_columns_only():
    d = vehicle(4, GAINS).design
    thesis, physical = observer_measurement(d, "thesis"), observer_measurement(d, "physical")
    assert np.array_equal(thesis[:, :14], physical[:, :14])
    assert not physical[:, 14:].any() and np.abs(thesis[:, 14:]).max() > 0.5
    a, b = vehicle(4, GAINS, measurement="thesis"), vehicle(4, GAINS, measurement="physical")
    for k in ("Ac", "Bc", "Cc", "Dc"):
        assert np.array_equal(getattr(a.controller, k), getattr(b.controller, k)), k
    assert np.allclose(np.sort_complex(a.poles()), np.sort_complex(b.poles()), rtol=1e-12, atol=1e-9)
    assert a.measurement == "thesis" and b.measurement == "physical" and vehicle(2, GAINS).measurement is None


def test_an_unknown_measurement_is_refused():
    with pytest.raises(ParameterError, match="measurement"):
        vehicle(4, GAINS, measurement="sensor")
    with pytest.raises(ParameterError, match="measurement"):
        semiactive_vehicle(8, GAINS, measurement=4)


@needs_compiler
def test_the_physical_measurement_reproduces_the_observer_tables_better_and_breaks_no_entry():
    """Vehicle 4's step J1 comes within tolerance, vehicle 8's closer; no entry of any table goes out."""
    q = questions.measurement_question(GAINS)
    r = q["reading"]
    changed = {c.key: c for c in r.changes}
    assert {c.vehicle for c in r.changes} == {4, 8}                  # nothing else moves
    j1_4, j1_8 = changed["4.4", 4, "J1"], changed["6.6", 8, "J1"]
    assert j1_4.within_before is False and j1_4.within_after and j1_4.better
    assert j1_8.better and abs(j1_8.relative_after) < abs(j1_8.relative_before)
    assert not r.moved_out and r.misses_after < r.misses_before
    assert all(t["physical"] < t["thesis"] for t in q["tables"].values())
    assert q["adopt"] == OBSERVER_MEASUREMENT == "physical"         # the default follows the evidence


# --------------------------------------------------------------------------- 2: how the peaks were read
@needs_compiler
def test_a_20_ms_printout_from_t_0_reproduces_every_printed_peak_at_once():
    q = questions.peak_question(GAINS)
    best = q["scan"][0]
    assert (best["interval"], best["offset"]) == (pytest.approx(PRINT_INTERVAL), 0.0)
    assert best["misses"] == 0 < q["dense"]["misses"] and best["rms"] < q["dense"]["rms"]
    assert q["step_offsets"] == [0.0]                      # the step fixes the alignment
    assert len(q["columns"]) == 16
    for c in q["columns"]:
        assert abs(c["printout"] - c["printed"]) <= c["tolerance"], c
    moved_in = {c.key for c in q["reading"].moved_in}
    assert ("6.4", 7, "peak_force") in moved_in and q["reading"].misses_after <= q["reading"].misses_before
    spike = q["spike"]
    assert spike["above_from"] > 0.18 - 1e-9 and spike["above_to"] < 0.20       # between two printed lines
    assert q["adopt"]


def test_records_from_entries_are_the_table_records():
    lin = run_study((1, 2, 3, 4), GAINS)
    assert records_from_entries((1, 2, 3, 4), lin) == table_records((1, 2, 3, 4), GAINS)


def test_compare_lists_exactly_the_changed_entries():
    before = table_records((1, 2), GAINS)
    after = table_records((1, 2), GAINS, print_interval=None)
    r = compare("dense", "", before, after)
    assert {c.key for c in r.changes} == {k.key for k, a in zip(before, after) if k.ours != a.ours}
    assert all(c.quantity.endswith("peak_force") for c in r.changes)
    with pytest.raises(ParameterError, match="different entries"):
        compare("x", "", before, before[:-1])


@needs_compiler
def test_the_held_loop_deciding_at_every_stage_is_the_compiled_simulation():
    """The numpy loop of the once-per-step reading, checked against the generated C on the first 0.3 s."""
    v = semiactive_vehicle(7, GAINS)
    case = road_case("step")
    ref = simulate(v.model, case.road, 0.3, dt=DT, backend="c", method="rk4", params=v.params)
    ours = onoff_simulation(7, "step", decide="stage", t_end=0.3)
    assert np.allclose(ours.t, ref.t, rtol=0, atol=1e-12)
    for name in ("F_a", "F_b", "z", "theta"):
        scale = np.max(np.abs(ref[name]))
        assert np.max(np.abs(ours[name] - ref[name])) <= 1e-9 * scale, name


def test_the_held_switch_loop_evaluates_the_numpy_backend_s_right_hand_side_and_outputs_exactly():
    """The loop's own lambdified functions, on Python floats, give the backend's numbers bit for bit."""
    from modelgen.thesis.switching import _held_backend
    be, _, rhs, outputs = _held_backend()
    rng = np.random.default_rng(6)
    p = be.parameter_vector({})
    for _ in range(5):
        x, w = rng.normal(scale=0.05, size=be.n_x), rng.normal(scale=0.1, size=be.n_w)
        p[[be.parameter_names.index(f"on_{c}") for c in "abcd"]] = rng.integers(0, 2, 4)
        u = np.zeros(be.n_u)
        want = be.rhs(0.25, x, u, w, p)
        got = np.array(rhs(0.25, x.tolist(), u.tolist(), w.tolist(), p.tolist()), dtype=float)
        assert np.array_equal(got, want)
        values = be.outputs(0.25, x, u, w, p)
        assert np.array_equal(np.array(outputs(0.25, x, u, w, p), dtype=float), [values[n] for n in be.output_names])


@needs_compiler
def test_deciding_the_switch_once_per_step_does_not_reproduce_vehicle_7s_step_J2_and_J3():
    q = questions.switching_question(GAINS)
    assert not q["adopt"]
    for key, record in q["targets"].items():
        assert record.within is False, key                                      # still outside
        change = {c.key: c for c in q["switching"].changes}[key]
        assert change.better, key                                               # though it moves toward it
    assert q["observer_stable_step"] < DT          # and the 2 ms step cannot be vehicle 8's (RK4 unstable)
    assert {c.vehicle for c in q["2 ms, once per step"].changes} <= {5, 7}


def test_onoff_simulation_refuses_what_it_cannot_run():
    with pytest.raises(ParameterError, match="on/off vehicles"):
        onoff_simulation(8, "step")
    with pytest.raises(ParameterError, match="decide"):
        onoff_simulation(7, "step", decide="sometimes")
    with pytest.raises(ParameterError, match="dt"):
        onoff_simulation(7, "step", dt=0.0)


# --------------------------------------------------------------------------- 3: vehicle 2's step J1
def test_the_road_height_columns_see_no_heave():
    """A road that rises under all four tyres together (the step, once the rear tyres are on it) moves no force."""
    for K in (thesis_gains()["K_r"][:, 14:], vehicle(2, "computed").K_r[:, 14:]):
        modes = questions.road_modes(K)
        assert np.max(np.abs(modes["heave"])) < 1e-5 * np.max(np.abs(modes["pitch"]))


def test_vehicle_2s_step_J1_is_not_in_its_road_height_columns():
    q = questions.vehicle2_question(GAINS)
    printed, tol = q["printed"]["J1"], q["scale"]["tolerance"]
    assert q["scale"]["J1"] > printed + tol                     # no scaling of the printed columns reaches it
    ours = table_entries(road_case("step").simulate(vehicle(2, GAINS)), vehicle(2, GAINS).params)
    for n in (1, 2, 3):                                          # the split J1 adds up to the table's entry
        total = sum(v["before"] + v["after"] for v in q["parts"][n].values())
        entry = ours["J1"] if n == 2 else table_entries(road_case("step").simulate(vehicle(n, GAINS)),
                                                        vehicle(n, GAINS).params)["J1"]
        assert total == pytest.approx(entry, rel=1e-12)
    diff = q["differences"]
    assert all(np.sign(diff[k]["ours"]) == np.sign(diff[k]["printed"]) for k in ("peak_force", "J2", "J3", "J4"))
    assert np.sign(diff["J1"]["ours"]) != np.sign(diff["J1"]["printed"])


@needs_compiler
def test_the_report_section_states_what_the_evidence_decided():
    from modelgen.report.open_questions import questions_section
    q1, q2 = questions.measurement_question(GAINS), questions.peak_question(GAINS)
    sw, q3 = questions.switching_question(GAINS), questions.vehicle2_question(GAINS)
    section = questions_section(q1, q2, sw, q3, GAINS)
    text = " ".join(getattr(b, "text", "") for b in section.blocks)
    tables = [b for b in section.blocks if b.kind == "table"]
    assert section.title == "Three open questions" and len(tables) >= 10
    listed = [row[0] for t in tables for row in t.rows if isinstance(row[0], str)]
    for reading in (q1["reading"], q2["reading"], sw["2 ms, once per step"]):
        for c in reading.changes:                              # every changed entry is in a table
            assert any(label.startswith(f"Table {c.table}, vehicle {c.vehicle},") for label in listed)
    assert text.count("Adopted as the study's default.") == int(q1["default"] == "physical") + int(q2["adopt"])
    assert ("Not resolved" in text) and ("does not reproduce them" in text) != sw["adopt"]
