"""FMU export: fmpy validates the units, runs them, and they agree with modelgen.simulate; bad input writes nothing."""

import json
import re
import zipfile
from xml.etree import ElementTree

import numpy as np
import pytest

from _codegen_support import HAVE_COMPILER, toy_model

fmpy = pytest.importorskip("fmpy", reason="fmpy (the `fmi` extra) runs and validates the FMUs")
from fmpy import simulate_fmu                      # noqa: E402
from fmpy.fmi2 import FMU2Model                    # noqa: E402
from fmpy.validation import validate_fmu           # noqa: E402

import modelgen                                    # noqa: E402
from modelgen import cli                           # noqa: E402
from modelgen.errors import BuildError             # noqa: E402
from modelgen.fmu import export_fmu                # noqa: E402
from modelgen.fmu.variables import base_unit, event_indicators   # noqa: E402
from modelgen.simulation.roads import SampledRoad  # noqa: E402
from modelgen.symbolic.model import Model          # noqa: E402
from modelgen.symbolic.registry import MODELS      # noqa: E402

pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")]

T_END = 1.0
ROAD_RATES = ("zd_lf", "zd_lr", "zd_rf", "zd_rr")
CONTROLS = ("F_1", "F_2", "F_3", "F_4")
COMPARED = ("z", "theta", "z1", "z2", "z3", "z4", "z_lf", "z_lr")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """One unit of each kind 'both' per vehicle, exported once for the module."""
    folder = tmp_path_factory.mktemp("fmus")
    return {name: export_fmu(name, folder / f"{name}.fmu").path
            for name in ("vehicle7dof", "vehicle7dof_onoff", "vehicle7dof_hydraulic")}


def _bump(right=1.0):
    """A half-sine bump (5 cm, 0.2 s) sampled every 10 ms: heights for modelgen, height rates for the FMU.

    The rates of linearly interpolated heights are constant between samples; fmpy's input table gives
    them as steps (two rows at every sample time), so that it stops there and integrates them exactly.
    """
    ts = np.linspace(0.0, 0.5, 51)
    front = np.where((ts >= 0.1) & (ts <= 0.3), 0.05 * np.sin(np.pi * (ts - 0.1) / 0.2), 0.0)
    rear = np.interp(ts - 0.1, ts, front, left=0.0)
    heights = np.stack([front, rear, right * front, right * rear])
    slopes = np.diff(heights, axis=1) / np.diff(ts)
    t = np.concatenate([np.repeat(ts, 2)[1:-1], [ts[-1], T_END]])
    rates = np.concatenate([np.repeat(slopes, 2, axis=1), np.zeros((4, 2))], axis=1)
    table = np.zeros(t.size, dtype=[("time", float)] + [(n, float) for n in ROAD_RATES + CONTROLS])
    table["time"] = t
    for name, row in zip(ROAD_RATES, rates):
        table[name] = row
    return SampledRoad(ts, heights), table, ts


def _relative(fmu_result, ref, names):
    """Largest difference over the run, relative to the peak of modelgen's signal, for each name."""
    out = {}
    for n in names:
        r = np.interp(fmu_result["time"], ref.t, ref[n])
        out[n] = float(np.max(np.abs(fmu_result[n] - r)) / np.max(np.abs(ref[n])))
    return out


def _model_description(path):
    with zipfile.ZipFile(path) as zf:
        return ElementTree.fromstring(zf.read("modelDescription.xml")), zf.namelist()


# Validation and contents ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["vehicle7dof", "vehicle7dof_onoff", "vehicle7dof_hydraulic"])
def test_fmpy_validation_reports_no_problem(fmus, name):
    from modelgen.parameters import MAX_MAGNITUDE, MIN_POSITIVE
    assert validate_fmu(str(fmus[name])) == []
    root, files = _model_description(fmus[name])
    model = MODELS[name]()
    assert root.find("ModelExchange") is not None and root.find("CoSimulation") is not None
    assert {f"sources/{name}_model.c", f"sources/{name}_fmi2.c", f"sources/{name}.h", "sources/buildDescription.xml",
            f"binaries/linux64/{name}.so", "modelDescription.xml"} == set(files)
    assert not any(f.endswith("fmi2Functions.h") for f in files)        # the importer brings the standard's headers
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    for p in model.parameters:
        v = variables[str(p)]
        spec = model.catalogue[str(p)]
        assert (v.get("causality"), v.get("variability")) == ("parameter", "tunable")
        assert float(v.find("Real").get("start")) == spec.value and v.find("Real").get("unit") == spec.unit
        assert v.get("description") == spec.description
        # the range modelgen accepts (its rule and the bounds), stated for the importer as the unit checks it
        low = {"positive": MIN_POSITIVE, "nonnegative": 0.0, "finite": -MAX_MAGNITUDE}[spec.rule]
        assert (float(v.find("Real").get("min")), float(v.find("Real").get("max"))) == (low, MAX_MAGNITUDE)
    for s in model.state_names:
        assert variables[s].get("initial") == "exact" and variables[f"der({s})"].find("Real").get("derivative")
    assert [variables[n].get("causality") for n in model.input_names + model.road_input_names] == \
        ["input"] * (len(model.input_names) + len(model.road_input_names))
    assert [variables[n].get("causality") for n in model.outputs] == ["output"] * len(model.outputs)
    units = {u.get("name") for u in root.find("UnitDefinitions")}
    assert {model.catalogue[str(p)].unit for p in model.parameters} <= units
    expected_indicators = {"vehicle7dof": 0, "vehicle7dof_onoff": 4}.get(name)
    if expected_indicators is not None:
        assert int(root.get("numberOfEventIndicators")) == expected_indicators


@pytest.mark.parametrize("kind, present, absent", [("me", "ModelExchange", "CoSimulation"),
                                                   ("cs", "CoSimulation", "ModelExchange")])
def test_one_kind_only(tmp_path, kind, present, absent):
    path = export_fmu("vehicle7dof", tmp_path / "v.fmu", kind=kind).path
    assert validate_fmu(str(path)) == []
    root, _ = _model_description(path)
    assert root.find(present) is not None and root.find(absent) is None
    solver = {v.get("name") for v in root.iter("ScalarVariable")} & {"solver.step", "solver.method"}
    assert solver == (set() if kind == "me" else {"solver.step", "solver.method"})


def test_a_users_model_exports_through_the_command_line(tmp_path, capsys):
    source = tmp_path / "mine.py"
    source.write_text("import sys\nsys.path.insert(0, %r)\nfrom _codegen_support import toy_model\n\n"
                      "def factory():\n    return toy_model()\n" % str(__import__("pathlib").Path(__file__).parent))
    status = cli.main(["fmu", "--model", f"{source}:factory", "--out", str(tmp_path / "toy.fmu"), "--format", "json"])
    out, err = capsys.readouterr()
    assert status == 0, err
    report = json.loads(out)
    assert report["model"] == "toy" and report["event_indicators"] == 2 and report["states"] == 3
    assert validate_fmu(report["path"]) == []


def test_event_indicators_are_the_switching_functions():
    x1, x2, zr = toy_model().states
    assert set(event_indicators(toy_model())) == {x2 * (x1 - zr), x2}      # Piecewise condition and sign
    assert event_indicators(MODELS["vehicle7dof"]()) == ()


def test_units_are_read_into_si_base_units():
    assert base_unit("N s/m") == (("kg", 1), ("s", -1))
    assert base_unit("1/(N^2 s)") == (("kg", -2), ("m", -2), ("s", 3))
    assert base_unit("kg m^2") == (("kg", 1), ("m", 2)) and base_unit("Pa") == (("kg", 1), ("m", -1), ("s", -2))
    assert base_unit("m^2/(s Pa^0.5)") is None          # FMI's exponents are integers
    assert base_unit("1") == () and base_unit("-") is None and base_unit("1/(m^2 s), 1/(rad^2 s)") is None


# Running it ---------------------------------------------------------------------------------------------

def test_passive_vehicle_agrees_with_modelgen_in_both_kinds(fmus):
    road, table, _ = _bump()
    model = MODELS["vehicle7dof"]()
    x0 = np.zeros(len(model.states))
    x0[model.state_names.index("z")] = 0.01
    x0[model.state_names.index("phid")] = 0.02
    start = {n: float(v) for n, v in zip(model.state_names, x0) if v}
    ref = modelgen.simulate("vehicle7dof", road, T_END, dt=1e-4, x0=x0)
    names = list(COMPARED) + ["phi", "F_a"]
    me = simulate_fmu(str(fmus["vehicle7dof"]), fmi_type="ModelExchange", stop_time=T_END, input=table,
                      output_interval=1e-3, relative_tolerance=1e-10, start_values=start, output=names,
                      record_events=False)
    cs = simulate_fmu(str(fmus["vehicle7dof"]), fmi_type="CoSimulation", stop_time=T_END, input=table,
                      output_interval=1e-3, start_values={**start, "solver.step": 1e-4}, output=names)
    for result in (me, cs):
        assert result["time"][-1] == pytest.approx(T_END)
        errors = _relative(result, ref, names)
        assert max(errors.values()) < 1e-6, errors


def test_a_parameter_set_through_fmpy_changes_the_response_as_in_modelgen(fmus):
    road, table, _ = _bump()
    stiff = 2.0 * MODELS["vehicle7dof"]().catalogue["k_f"].value
    base = modelgen.simulate("vehicle7dof", road, T_END, dt=1e-4)
    ref = modelgen.simulate("vehicle7dof", road, T_END, dt=1e-4, params={"k_f": stiff})
    for kind, extra in (("ModelExchange", {}), ("CoSimulation", {"solver.step": 1e-4})):
        result = simulate_fmu(str(fmus["vehicle7dof"]), fmi_type=kind, stop_time=T_END, input=table,
                              output_interval=1e-3, relative_tolerance=1e-10, start_values={"k_f": stiff, **extra},
                              output=list(COMPARED), record_events=False)
        assert max(_relative(result, ref, COMPARED).values()) < 1e-6
        assert max(_relative(result, base, COMPARED).values()) > 1e-2     # and the change shows


def test_co_simulation_with_kutta_merson_and_a_coarse_step_converges(fmus):
    road, table, _ = _bump()
    ref = modelgen.simulate("vehicle7dof", road, T_END, dt=1e-3, method="kutta-merson")
    cs = simulate_fmu(str(fmus["vehicle7dof"]), fmi_type="CoSimulation", stop_time=T_END, input=table,
                      output_interval=1e-2, start_values={"solver.step": 1e-3, "solver.method": 1},
                      output=list(COMPARED))
    # the same method and step as modelgen (10 internal steps per communication step): the same numbers
    assert max(_relative(cs, ref, COMPARED).values()) < 1e-9


def _event_times(path, table):
    """Run the on/off vehicle through Model Exchange; the times at which fmpy entered event mode."""
    now, events = [0.0], []

    def log(call):
        hit = re.match(r"fmi2SetTime\(.*time=([-+0-9.eE]+)", call)
        if hit:
            now[0] = float(hit.group(1))
        elif call.startswith("fmi2EnterEventMode"):
            events.append(now[0])

    result = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=T_END, input=table, output_interval=1e-3,
                          relative_tolerance=1e-10, output=list(COMPARED), record_events=False, fmi_call_logger=log,
                          timeout=60)
    return result, np.array(events)


def _distinct(times, gap):
    """The sorted times with those less than ``gap`` after the previous one left out."""
    times = np.sort(np.asarray(times, dtype=float))
    return times[np.concatenate([[True], np.diff(times) > gap])] if times.size else times


def test_onoff_vehicle_stops_at_the_switches_and_agrees_with_the_fixed_step(fmus):
    road, table, samples = _bump()
    result, events = _event_times(fmus["vehicle7dof_onoff"], table)
    assert result["time"][-1] == pytest.approx(T_END)
    at_samples = np.array([np.min(np.abs(samples - e)) < 1e-9 for e in events])
    assert at_samples.sum() == samples.size - 1          # an input event at every sample time inside the run
    switches = events[~at_samples]
    # modelgen's fixed-step run, independently: where rate * corner rate (the on/off law) changes sign
    fine = modelgen.simulate("vehicle7dof_onoff", road, T_END, dt=2.5e-5)
    crossings = []
    for corner in "abcd":
        power = fine[f"defl_rate_{corner}"] * fine[f"zd_{corner}"]
        crossings += list(fine.t[np.nonzero(np.sign(power[1:]) * np.sign(power[:-1]) < 0)[0]])
    # the left and right corners switch together on this road: one switch, whichever corners it is at
    switches, crossings = _distinct(switches, 1e-6), _distinct(crossings, 1e-6)
    assert len(switches) >= 10
    assert len(switches) == len(crossings)
    assert np.max(np.abs(np.sort(switches) - crossings)) < 1e-3
    # first-order convergence of the fixed step towards the located switches
    coarse = modelgen.simulate("vehicle7dof_onoff", road, T_END, dt=4e-4)
    names = [n for n in COMPARED if not n.startswith("z_")]
    e_fine, e_coarse = (max(_relative(result, r, names).values()) for r in (fine, coarse))
    assert e_fine < 2e-4 and e_fine < e_coarse / 4, (e_fine, e_coarse)


def test_a_sliding_switch_is_refused_with_a_message_not_crawled_through(fmus, capsys):
    _, table, _ = _bump(right=0.5)            # an asymmetric bump: the on/off law slides near the end
    # fmpy's own logger prints the unit's message (a logger of one's own stays registered in fmpy's C proxy
    # after the run and crashes the next unit that logs)
    with pytest.raises(fmpy.fmi1.FMICallException, match="fmi2EnterEventMode failed"):
        simulate_fmu(str(fmus["vehicle7dof_onoff"]), fmi_type="ModelExchange", stop_time=T_END, input=table,
                     output_interval=1e-3, relative_tolerance=1e-10, output=["z"], record_events=False,
                     timeout=120)
    printed = capsys.readouterr().out
    assert "[ERROR] fmi2EnterEventMode: 64 events between t = " in printed and "switching law slides" in printed
    # the fixed step of Co-Simulation runs it, as modelgen does
    road, table, _ = _bump(right=0.5)
    cs = simulate_fmu(str(fmus["vehicle7dof_onoff"]), fmi_type="CoSimulation", stop_time=T_END, input=table,
                      output_interval=1e-3, start_values={"solver.step": 1e-4}, output=list(COMPARED))
    ref = modelgen.simulate("vehicle7dof_onoff", road, T_END, dt=1e-4)
    assert max(_relative(cs, ref, COMPARED).values()) < 1e-9


def test_directional_derivatives_match_finite_differences(tmp_path):
    model = toy_model()
    path = export_fmu(model, tmp_path / "toy.fmu", kind="me").path
    root, _ = _model_description(path)
    vr = {v.get("name"): int(v.get("valueReference")) for v in root.iter("ScalarVariable")}
    unzipped = tmp_path / "toy"
    fmpy.extract(str(path), str(unzipped))
    fmu = FMU2Model(guid=root.get("guid"), unzipDirectory=str(unzipped), modelIdentifier="toy", instanceName="t")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.3)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.enterContinuousTimeMode()
        fmu.setTime(0.3)
        x = np.array([0.2, -0.4, 0.05])
        inputs = {"F": 0.7, "wr": -0.2}
        fmu.setReal([vr[n] for n in inputs], list(inputs.values()))
        unknowns = [vr[f"der({s})"] for s in model.state_names] + [vr["spring"], vr["damper"], vr["limited"]]
        knowns = [vr[s] for s in model.state_names] + [vr[n] for n in inputs]

        def values(xv, uv):
            fmu.setContinuousStates((fmpy.fmi2.fmi2Real * 3)(*xv), 3)
            fmu.setReal([vr[n] for n in inputs], list(uv))
            return np.array(fmu.getReal(unknowns))

        base_u = np.array(list(inputs.values()))
        h = 1e-6
        for j, known in enumerate(knowns):
            dx, du = np.zeros(3), np.zeros(2)
            (dx if j < 3 else du)[j if j < 3 else j - 3] = h
            fd = (values(x + dx, base_u + du) - values(x - dx, base_u - du)) / (2 * h)
            values(x, base_u)
            seed = np.zeros(len(knowns))
            seed[j] = 1.0
            analytic = np.array(fmu.getDirectionalDerivative(unknowns, knowns, list(seed)))
            np.testing.assert_allclose(analytic, fd, rtol=1e-6, atol=1e-8, err_msg=f"column {j}")
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_a_parameter_outside_its_rule_is_refused_by_the_unit(fmus, capsys):
    """What modelgen refuses, the unit refuses, with the parameter named in its log: its rule, and the bounds
    (a positive value below 1e-12, any beyond 1e12 in magnitude), which the unit applied no bound of before."""
    from modelgen.errors import ParameterError
    from modelgen.parameters import MAX_MAGNITUDE, MIN_POSITIVE
    for value in (-1.0, 0.0, MIN_POSITIVE / 2, 2 * MAX_MAGNITUDE):
        with pytest.raises(ParameterError):
            modelgen.load("vehicle7dof", verbose=False).parameter_vector({"M_s": value})
        with pytest.raises(Exception, match="fmi2SetReal|failed"):
            simulate_fmu(str(fmus["vehicle7dof"]), fmi_type="CoSimulation", stop_time=0.01, output_interval=1e-3,
                         start_values={"M_s": value}, validate=False, debug_logging=True)
        assert f"fmi2SetReal: parameter M_s = {value:g} is refused: it must be positive" in capsys.readouterr().out


# Bad input -----------------------------------------------------------------------------------------------

def _no_temporaries(folder):
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")] == []


def test_bad_input_is_one_clear_message_and_writes_nothing(tmp_path, capsys, monkeypatch):
    assert cli.main(["fmu", "no_such_model", "--out", str(tmp_path / "x.fmu")]) == 2
    assert "unknown model 'no_such_model'" in capsys.readouterr().err
    with pytest.raises(BuildError, match="unknown model"):
        export_fmu("no_such_model", tmp_path / "x.fmu")
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(BuildError, match="does not exist"):
        export_fmu("vehicle7dof", blocker / "x.fmu")
    with pytest.raises(BuildError, match="must end in .fmu"):
        export_fmu("vehicle7dof", tmp_path / "x.zip")
    with pytest.raises(BuildError, match="`kind` must be one of"):
        export_fmu("vehicle7dof", tmp_path / "x.fmu", kind="fmi3")
    # a name the FMU cannot take: an output named like a state's derivative
    toy = toy_model()
    clash = Model("clash", toy.states, toy.inputs, toy.road_inputs, list(toy.rhs), toy.catalogue,
                  outputs={"der(x1)": toy.states[1]})
    with pytest.raises(BuildError, match="two variables named 'der\\(x1\\)'"):
        export_fmu(clash, tmp_path / "clash.fmu")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_a_failed_compile_leaves_the_older_unit_whole(tmp_path, monkeypatch):
    path = tmp_path / "toy.fmu"
    export_fmu(toy_model(), path, kind="me")
    before = path.read_bytes()
    monkeypatch.setenv("CC", "false")                    # a "compiler" that fails
    with pytest.raises(BuildError, match="compiling the FMU of toy failed"):
        export_fmu(toy_model(), path, kind="cs")
    assert path.read_bytes() == before and _no_temporaries(tmp_path)


# The source FMU and the README -----------------------------------------------------------------------------

@pytest.mark.slow
def test_the_source_fmu_builds_with_fmpy_and_runs_as_the_shipped_binary(fmus, tmp_path):
    import subprocess
    import sys
    road, table, _ = _bump()
    source = tmp_path / "source.fmu"
    with zipfile.ZipFile(fmus["vehicle7dof"]) as zin, zipfile.ZipFile(source, "w") as zout:
        for info in zin.infolist():
            if not info.filename.startswith("binaries/"):
                zout.writestr(info, zin.read(info.filename))
    # fmpy's own build (CMake, its headers), from buildDescription.xml, warnings as errors
    proc = subprocess.run([sys.executable, "-m", "fmpy", "compile", "--all-warnings", "--warning-as-error",
                           str(source)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with zipfile.ZipFile(source) as zf:
        assert "binaries/linux64/vehicle7dof.so" in zf.namelist()
    runs = [simulate_fmu(str(p), fmi_type="CoSimulation", stop_time=T_END, input=table, output_interval=1e-3,
                         output=list(COMPARED)) for p in (fmus["vehicle7dof"], source)]
    assert max(_relative(runs[1], _AsRef(runs[0]), COMPARED).values()) < 1e-12


class _AsRef:
    """An fmpy result seen as a modelgen result (``t`` and items), to compare two fmpy runs."""

    def __init__(self, result):
        self.t, self._r = result["time"], result

    def __getitem__(self, name):
        return self._r[name]


@pytest.mark.slow
def test_the_readme_commands_run(tmp_path):
    import subprocess
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"## Use it in other tools.*?```sh\n(.*?)```", text, re.S).group(1)
    for line in block.strip().splitlines():
        proc = subprocess.run(line, shell=True, cwd=tmp_path, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (line, proc.stderr)
        assert "Warning" not in proc.stdout + proc.stderr, (line, proc.stdout, proc.stderr)
    # what the README says of them: the road's rates as steps integrate to the sampled heights, and each unit
    # agrees with modelgen over those heights, with the parameters its command sets
    t = np.linspace(0.0, 1.0, 1001)
    bump = lambda t0: np.where((t >= t0) & (t <= t0 + 0.2), 0.05 * np.sin(np.pi * (t - t0) / 0.2), 0.0)
    road = SampledRoad(t, np.stack([bump(0.1), bump(0.2), 0 * t, 0 * t]))
    for name, params, tolerance in (("me.csv", None, 1e-4), ("cs.csv", {"k_f": 20000.0}, 1e-12)):
        data = np.genfromtxt(tmp_path / name, delimiter=",", names=True)
        assert data["time"][0] == 0.0 and data["time"][-1] == pytest.approx(1.0)
        ref = modelgen.simulate("vehicle7dof", road, 1.0, dt=1e-4, params=params)
        assert max(_relative(data, ref, ("z", "theta", "z1")).values()) < tolerance, name
