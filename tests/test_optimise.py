"""Design optimisation on the sensitivities: against a dense grid, constraints, and every refusal."""

import json

import numpy as np
import pytest

import modelgen
from modelgen import cli
from modelgen.errors import ParameterError
from modelgen.simulation.objectives import Metric, parse_objective
from modelgen.thesis.damping import grid_search, optimise_vehicle, thesis_metrics
from modelgen.thesis.roadfit import road_case

OVER = {"c_f": (500.0, 4000.0), "c_r": (100.0, 2000.0)}


@pytest.fixture(scope="module")
def grid():
    return grid_search(1, OVER, "J1+J2+J3+J4", n=15)


def test_gradient_optimum_agrees_with_a_dense_grid_in_far_fewer_simulations(grid):
    res = optimise_vehicle(1, OVER)
    assert res.success, res.message
    for j, name in enumerate(OVER):
        spacing = grid["grid"][j][1] - grid["grid"][j][0]
        assert abs(res.params[name] - grid["best"][name]) <= spacing, name
    assert res.fun <= grid["best_value"] * (1 + 1e-9)
    assert grid["simulations"] == 225
    assert res.simulations * 5 < grid["simulations"], res.simulations
    assert len(res.history) == res.nit + 1 and res.history[0]["simulations"] == 1
    objective = [h["objective"] for h in res.history]
    assert objective[-1] < objective[0]
    lbfgs = optimise_vehicle(1, OVER, method="L-BFGS-B")
    for name in OVER:
        assert lbfgs.params[name] == pytest.approx(res.params[name], rel=0.02)


def test_a_constraint_holds_at_the_optimum(grid):
    free = optimise_vehicle(1, OVER)
    assert free.constraints is None
    j4_free = thesis_metrics()["J4"]
    case = road_case("bump")
    r = modelgen.simulate("vehicle7dof", case.road, case.t_end, dt=0.0005, params=free.params,
                          outputs=j4_free.signals)
    limit = 0.95 * j4_free.value(r, modelgen.parameters.APPENDIX_A.defaults())
    res = optimise_vehicle(1, OVER, constraints=(f"J4<={limit!r}",))
    assert res.success, res.message
    (value,) = res.constraints.values()
    assert value <= limit * (1 + 1e-6)
    assert value >= limit * (1 - 1e-3)          # active: the free optimum breaks it
    assert res.fun >= free.fun


class _NotFinite(Metric):
    name = "nan"
    # What it reads does not matter (its value is NaN whatever the run): F_a, so that the run's sensitivity
    # model (c_f, d[F_a]/d[c_f]) is the one test_sensitivities' batch test builds, not a build of its own.
    signals = ("F_a",)

    def value(self, result, params):
        return float("nan")

    def gradient(self, result, params):
        return dict.fromkeys(result.sensitivities, 0.0)


@pytest.mark.parametrize("over, kwargs, match", [
    ({"c_q": (1, 2)}, {}, "unknown parameter 'c_q'"),
    ({"c_f": (2000, 100)}, {}, "is empty"),
    ({"c_f": (100, 100)}, {}, "is empty"),
    ({"c_f": (-100, 2000)}, {}, "outside the parameter's rule"),
    ({}, {}, "non-empty dict"),
    ({"c_f": (100, 2000)}, {"constraints": ("J9<=0.5",)}, "unknown metric 'J9'"),
    ({"c_f": (100, 2000)}, {"constraints": ("J4<0.5",)}, "not of the form"),
    ({"c_f": (100, 2000)}, {"constraints": ("J4<=0.5",), "method": "L-BFGS-B"}, "need method 'SLSQP'"),
    ({"c_f": (100, 2000)}, {"method": "Nelder-Mead"}, "unknown `method`"),
    ({"c_f": (100, 2000)}, {"objective": "J1+J7"}, "unknown metric 'J7'"),
])
def test_bad_design_input_is_refused_before_any_simulation(over, kwargs, match, monkeypatch):
    calls = []
    monkeypatch.setattr("modelgen.simulation.optimise.simulate", lambda *a, **k: calls.append(1))
    objective = kwargs.pop("objective", "J1+J2+J3+J4")
    with pytest.raises(ParameterError, match=match):
        optimise_vehicle(1, over, objective, **kwargs)
    assert not calls


def test_an_objective_not_finite_at_the_start_is_refused():
    case = road_case("bump")
    with pytest.raises(ParameterError, match="is nan at the start"):
        modelgen.optimise("vehicle7dof", case.road, _NotFinite(), over={"c_f": (100.0, 2000.0)}, t_end=0.5,
                          dt=0.002)


def test_objective_expressions():
    m = thesis_metrics()
    obj = parse_objective("2*J1 + J4", m)
    assert [(a, t.name) for a, t in obj.terms] == [(2.0, "J1"), (1.0, "J4")]
    assert [(a, t.name) for a, t in parse_objective("1e-3*J2+J3", m).terms] == [(1e-3, "J2"), (1.0, "J3")]
    with pytest.raises(ParameterError, match="not '\\[number \\*\\] metric'"):
        parse_objective("J1*J2", m)


def test_the_command_prints_progress_json_and_a_plot(tmp_path, capsys):
    plot = tmp_path / "history.png"
    status = cli.main(["optimise", "--over", "c_f=500:4000", "--maxiter", "4", "--plot", str(plot)])
    out, err = capsys.readouterr()
    assert status == 0, err
    lines = out.splitlines()
    assert sum(line.startswith("iteration") for line in lines) >= 2
    assert all(len(line) <= 100 for line in lines)
    assert plot.stat().st_size > 1000
    status = cli.main(["optimise", "--over", "c_f=500:4000", "--maxiter", "3", "--format", "json"])
    out, err = capsys.readouterr()
    assert status == 0, err
    data = json.loads(out)
    assert set(data["optimum"]) == {"c_f"}
    assert data["history"][0]["iteration"] == 0 and data["history"][-1]["simulations"] <= data["simulations"]
    assert data["simulations"] >= len(data["history"]) - 1


@pytest.mark.parametrize("args, match", [
    (["--over", "c_f"], "is not NAME=LO:HI"),
    (["--over", "c_f=a:b"], "are not numbers"),
    (["--over", "c_f=3000:100"], "is empty"),
    (["--vehicle", "5"], "cannot be designed"),
    (["--constraint", "J8<=1"], "unknown metric 'J8'"),
])
def test_the_command_refuses_bad_input_on_one_line(args, match, capsys):
    status = cli.main(["optimise", *args])
    out, err = capsys.readouterr()
    assert status == 2 and not out
    assert err.startswith("python -m modelgen optimise: error: ") and match in err
    assert len(err.strip().splitlines()) == 1


def test_passive_design_section_on_the_bump():
    from modelgen.report.design_section import design_section
    from modelgen.thesis import transcription
    from modelgen.thesis.damping import passive_design

    data = passive_design(roads=("bump",))
    d = data["bump"]
    # the compiled nonlinear runs of vehicles 1 and 6 agree with the printed sums (Tables 3.1 and 6.3) to 1%
    printed = transcription.TABLES["3.1"]["values"][1]
    assert d["printed"][1] == pytest.approx(sum(printed[q] for q in ("J1", "J2", "J3", "J4")))
    assert d["computed"][1] == pytest.approx(d["printed"][1], rel=0.01)
    assert d["computed"][6] == pytest.approx(d["printed"][6], rel=0.01)
    # the optimum is no worse than either passive vehicle and is a stationary point inside the bounds
    assert d["objective"] < d["computed"][6] < d["computed"][1]
    assert all(lo < d["optimum"][k] < hi for k, (lo, hi) in (("c_f", (50, 5000)), ("c_r", (50, 5000))))
    assert all(abs(g) * 5000 < 1e-3 * d["objective"] for g in d["gradient"].values())
    assert d["toward_active"][2] == pytest.approx(d["improvement"] / d["active_improvement"][2])
    section = design_section(data)
    (table,) = [b for b in section.blocks if b.kind == "table"]
    assert [r[1].split(" (")[0] for r in table.rows] == ["vehicle 1", "vehicle 6", "best passive", "vehicle 2",
                                                          "vehicle 3", "vehicle 4"]
