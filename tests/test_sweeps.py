"""The actuator sweeps of section 5.2 (Figures 5.5, 5.6, 5.10, 5.11): the folded loop, and the thesis's claims on the curves."""

import json
import subprocess
import sys

import numpy as np
import pytest
from _codegen_support import needs_compiler

from modelgen.linear import actuators as act
from modelgen.thesis import sweeps as sw
from modelgen.errors import ParameterError
from modelgen.linear.system import closed_loop
from modelgen.simulation.linear import stable_substeps
from modelgen.thesis.roadfit import road_case
from modelgen.thesis.vehicles import vehicle

from _numerics import actuated_loop_by_hand

TAU_POINTS = (0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
OMEGA_POINTS = (0.5, 1.0, 2.0, 5.0, 10.0, 20.0)


@pytest.fixture(scope="module")
def tau_sweep():
    return sw.run_sweep("tau", TAU_POINTS)


@pytest.fixture(scope="module")
def omega_sweep():
    return sw.run_sweep("omega", OMEGA_POINTS)


def _rk4(F, G, road, t_end, dt):
    k, (Phi, G0, Gh, G1) = stable_substeps(F, G, dt)
    h = dt / k
    t = np.arange(int(round(t_end / h)) + 1) * h
    z = np.zeros((F.shape[0], t.size))
    for i in range(t.size - 1):
        z[:, i + 1] = Phi @ z[:, i] + G0 @ road.heights(t[i]) + Gh @ road.heights(t[i] + h / 2) \
            + G1 @ road.heights(t[i + 1])
    return t, z


# ----------------------------------------------------------------------------- the folded controller
def _height_form(A):
    """Road heights (states 14-17) as known inputs: ``(F, G)``."""
    keep = list(range(14)) + list(range(18, A.shape[0]))
    return A[np.ix_(keep, keep)], A[np.ix_(keep, list(range(14, 18)))]


@pytest.mark.parametrize("actuator", [act.first_order_actuator(0.05), act.second_order_actuator(2 * np.pi * 3.0, 1.0),
                                      act.ideal_actuator()], ids=["first", "second", "ideal"])
def test_folded_controller_is_the_loop_written_out(actuator):
    v4 = vehicle(4, "thesis")
    A, B = actuated_loop_by_hand(v4, actuator)
    loop = closed_loop(v4.plant, act.with_actuator(v4.controller, actuator), outputs=())
    np.testing.assert_allclose(loop.A, A, rtol=1e-14, atol=1e-12)     # (x, x_hat, xa) both: folding adds nothing
    assert np.array_equal(loop.B, B)


def test_folded_controller_trajectories_match_the_loop_written_out():
    """Same bump run of both forms (numpy RK4, 0.6 s): equal to round-off."""
    v4 = vehicle(4, "thesis")
    a = act.first_order_actuator(0.03)
    F1, G1 = _height_form(actuated_loop_by_hand(v4, a)[0])
    h = closed_loop(v4.plant, act.with_actuator(v4.controller, a), outputs=()).height_input_form()
    road = road_case("bump").road
    _, z1 = _rk4(F1, G1, road, 0.6, 0.002)
    _, z2 = _rk4(h.A, h.B, road, 0.6, 0.002)
    assert np.max(np.abs(z1 - z2)) <= 1e-12 * np.max(np.abs(z1))


@needs_compiler
def test_compiled_run_of_folded_controller_matches_the_linear_loop():
    """The sweep's path (compiled 7-DOF model, exact kinematics, RK4 1 ms) against the linear loop."""
    from modelgen.simulation import simulate
    v4 = vehicle(4, "thesis")
    a = act.second_order_actuator(2 * np.pi * 2.0, 1.0)
    case = road_case("bump")
    F, G = _height_form(actuated_loop_by_hand(v4, a)[0])
    t, z = _rk4(F, G, case.road, 1.5, 0.001)
    res = simulate("vehicle7dof", case.road, 1.5, dt=0.001, controller=act.with_actuator(v4.controller, a),
                   params=v4.params, outputs=())
    for i, name in enumerate(("phid", "thd", "phi", "theta", "z", "zd")):
        assert np.max(np.abs(res[name] - z[i])) <= 5e-3 * np.max(np.abs(z[i])), name


def test_percent_of_ideal_definition():
    assert sw.percent_of_ideal(10.0, 4.0, [10.0, 4.0, 7.0, 1.0]) == pytest.approx([0.0, 100.0, 50.0, 150.0])
    with pytest.raises(ParameterError, match="does not improve"):
        sw.percent_of_ideal(1.0, 1.0, 0.5)


# ----------------------------------------------------------------------------- the sweep itself
@needs_compiler
def test_sweep_ends_meet_the_references(tau_sweep):
    """A very fast actuator is the ideal one (100 %), a very slow one nearly passive."""
    fast = sw.run_sweep("tau", [1e-4, 30.0])
    for q in sw.QUANTITIES:
        assert fast.percent[q][0] == pytest.approx(100.0, abs=0.5), q
        assert abs(fast.percent[q][1]) < 10.0, q
    assert tau_sweep.dt == pytest.approx(0.001)            # the study's 2 ms halved for the observer's poles


@needs_compiler
def test_sweep_does_not_depend_on_the_step(omega_sweep):
    fine = sw.run_sweep("omega", OMEGA_POINTS, dt=0.0005)
    for q in sw.QUANTITIES:
        assert np.max(np.abs(fine.percent[q] - omega_sweep.percent[q])) < 0.5, q


@needs_compiler
def test_ideal_reference_is_vehicle_4_of_the_linear_study(tau_sweep):
    """The compiled (exact-kinematics) vehicle 4 against the linear study's simulation of Table 4.3."""
    from modelgen.thesis.metrics import table_entries
    case = road_case("bump")
    lin = table_entries(case.simulate(vehicle(4, "thesis")), vehicle(4, "thesis").params)
    for q in ("J1", "J2", "J3", "J4"):
        assert tau_sweep.ideal[q] == pytest.approx(lin[q], rel=0.01), q


# ----------------------------------------------------------------------------- the thesis's claims (section 5.2)
@needs_compiler
def test_first_order_steep_loss_above_tau_0_1(tau_sweep):
    """"increasing the time constant above 0.1 seconds does dramatically decrease suspension performance"."""
    p = {q: dict(zip(TAU_POINTS, tau_sweep.percent[q])) for q in sw.QUANTITIES}
    for q in sw.QUANTITIES:
        assert p[q][0.1] - p[q][1.0] > 40.0, q                       # a loss of 40-70 points
        assert p[q][0.1] - p[q][1.0] > p[q][0.01] - p[q][0.1], q     # more than over the decade below
        assert np.all(np.diff(tau_sweep.percent[q][3:]) < 0), q      # and monotone


@needs_compiler
def test_first_order_curves_flatten_below_tau_0_1_for_the_costs_and_pitch(tau_sweep):
    """"for an actuator with time constant less than about 0.1 seconds, the performance curves flatten out"."""
    p = {q: dict(zip(TAU_POINTS, tau_sweep.percent[q])) for q in sw.QUANTITIES}
    for q in ("J1", "J2", "J4", "total", "peak pitch"):
        assert abs(p[q][0.01] - p[q][0.1]) < 20.0, q
    for q in sw.QUANTITIES:
        assert abs(p[q][0.01] - p[q][0.02]) < 6.0, q                 # flat at the fast end


@needs_compiler
def test_thesis_flattening_claim_does_not_hold_for_peak_bounce_roll_and_J3(tau_sweep):
    """Where the claim fails: between 0.01 and 0.1 s the bounce and roll peaks and J3 (tyre deflection,
    wheel hop at 6.5-8.7 Hz) lose 25-45 points, most of it between 0.03 and 0.1 s."""
    p = {q: dict(zip(TAU_POINTS, tau_sweep.percent[q])) for q in sw.QUANTITIES}
    for q in ("peak bounce", "peak roll", "J3"):
        assert p[q][0.01] - p[q][0.1] > 25.0, q


@needs_compiler
def test_second_order_little_improvement_below_1_hz(omega_sweep):
    """"At frequencies below about 1 Hertz, the performance is not significantly improved over the passive"."""
    p = {q: dict(zip(OMEGA_POINTS, omega_sweep.percent[q])) for q in sw.QUANTITIES}
    assert p["total"][0.5] < 10.0
    for q in sw.QUANTITIES:
        if q != "peak pitch":
            assert p[q][0.5] < 20.0, q
    # the exception: pitch (0.91 Hz mode) keeps about a third of its improvement at 0.5 Hz
    assert 20.0 < p["peak pitch"][0.5] < 40.0
    for q in sw.QUANTITIES:                                          # the rapid rise past the body modes
        assert p[q][2.0] - p[q][0.5] > 25.0, q


@needs_compiler
def test_second_order_little_further_gain_above_10_hz(omega_sweep):
    """"Above 10 Hertz, further improvement is not possible": the curves are near their ideal limit by 10 Hz."""
    p = {q: dict(zip(OMEGA_POINTS, omega_sweep.percent[q])) for q in sw.QUANTITIES}
    for q in sw.QUANTITIES:
        assert p[q][10.0] > 80.0, q
        assert p[q][20.0] - p[q][10.0] < 10.0, q        # bounce peak and J3 still gain 8-9 points; the rest < 4
        assert p[q][20.0] - p[q][10.0] < (p[q][10.0] - p[q][2.0]) / 3, q


# ----------------------------------------------------------------------------- input, figures, command
@pytest.mark.parametrize("call, message", [
    (lambda: sw.run_sweep("speed"), "unknown sweep"),
    (lambda: sw.sweep_values("tau", 1), "at least 2"),
    (lambda: sw.run_sweep("tau", [0.1, -0.01]), "tau_h"),
    (lambda: sw.run_sweep("omega", [0.0]), "omega_n"),
    (lambda: sw.run_sweep("omega", [1.0], zeta=-0.5), "zeta"),
    (lambda: sw.run_sweep("tau", [0.1], zeta=1.0), "second-order"),
    (lambda: sw.figure_loop("4.10"), "no actuator loop"),
])
def test_bad_input_is_refused(call, message):
    with pytest.raises(ParameterError, match=message):
        call()


def test_figure_loops_are_stable_and_bracket_vehicle_4():
    """Figures 5.2-5.9: tau_h = 0.01 s and 10 Hz are close to vehicle 4, 1 s and 0.5 Hz far from it."""
    from modelgen.linear import frequency as fr
    f = np.linspace(0.5, 15.0, 60)
    ref = np.abs(vehicle(4, "thesis").loop(outputs=fr.BODY_OUTPUTS).height_response(f))[0, 0]
    for number in sw.FREQUENCY_FIGURES:
        loop = sw.figure_loop(number)
        assert np.max(np.linalg.eigvals(loop.A).real) <= 1e-9
    near = np.abs(sw.figure_loop("5.4").height_response(f))[0, 0]
    far = np.abs(sw.figure_loop("5.2").height_response(f))[0, 0]
    assert np.max(np.abs(near - ref)) < 0.1 * np.max(ref)
    assert np.max(np.abs(far - ref)) > 0.3 * np.max(ref)


@needs_compiler
def test_figures_are_drawn(tmp_path, tau_sweep, omega_sweep):
    from modelgen.report import figures
    paths = figures.draw_sweep_figures(tmp_path, {"tau": tau_sweep, "omega": omega_sweep})
    assert sorted(paths) == ["5.10", "5.11", "5.5", "5.6"]
    for p in paths.values():
        assert p.stat().st_size > 10_000
    with pytest.raises(ParameterError, match="needs the 'omega' sweep"):
        figures.thesis_sweep_figure("5.10", tmp_path / "x.png", tau_sweep)
    assert figures.thesis_figure("5.8", tmp_path / "f58.png", loop=sw.figure_loop("5.8")).exists()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "modelgen", "sweep", *args], capture_output=True, text=True)


@needs_compiler
def test_command_json_and_text():
    r = _cli("omega", "--points", "3", "--format", "json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert [rec["omega_n_hz"] for rec in data["records"]] == pytest.approx([0.5, np.sqrt(10.0), 20.0])
    assert set(sw.QUANTITIES) <= set(data["records"][0])
    assert "\r" not in r.stderr                                     # no progress bar when stderr is not a terminal
    r = _cli("tau", "--points", "2", "--no-progress")
    assert r.returncode == 0 and r.stderr == ""
    assert "tau_h (s)" in r.stdout and len(r.stdout.strip().splitlines()) == 7   # the definition wraps at 100 columns


@pytest.mark.parametrize("args", [("speed",), ("tau", "--points", "1"), ("tau", "--points", "x")])
def test_command_refuses_bad_input(args):
    r = _cli(*args)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "error" in r.stderr
