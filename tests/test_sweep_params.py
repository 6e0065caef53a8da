"""Parameter sweeps: designs, validation before any run, failing runs as rows, the figure, the command, and a Dask cluster."""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sys
import threading
import time
from types import SimpleNamespace

import numpy as np
import pytest

import modelgen.thesis.sweep_metrics as sweep_metrics
from modelgen.errors import ParameterError
from modelgen.parameters import APPENDIX_A
from modelgen.simulation import cluster as cl
from modelgen.simulation import sweep as sw
from modelgen.simulation.designs import MAX_RUNS, LatinHypercube, Normal, Samples, Uniform, run_table
from modelgen.thesis.metrics import QUANTITIES, table_entries
from modelgen.thesis.roadfit import road_case

from _codegen_support import needs_compiler

pd = pytest.importorskip("pandas", reason="sweep tables need pandas: pip install 'modelgen[distributed]'")

#: A short bump (1 s: the rear tyres have left it): a run costs a few ms.
CASE = road_case("bump", t_end=1.0)
DT = 0.002
NAMES = APPENDIX_A.defaults().keys()


def _sweep(params, **kw):
    return sw.sweep("vehicle7dof", CASE.road, CASE.t_end, dt=DT, params=params, **kw)


# --------------------------------------------------------------------------- designs
def test_a_grid_is_the_full_factorial_with_the_last_axis_fastest():
    t = run_table({"k_f": [1.0, 2.0, 3.0], "c_f": [10.0, 20.0]}, NAMES)
    assert t.kind == "grid" and t.n == 6 and t.names == ("k_f", "c_f")
    assert t.columns["k_f"].tolist() == [1, 1, 2, 2, 3, 3]
    assert t.columns["c_f"].tolist() == [10, 20, 10, 20, 10, 20]
    assert t.axes == {"k_f": [1.0, 2.0, 3.0], "c_f": [10.0, 20.0]}


def test_samples_come_as_a_mapping_or_a_dataframe():
    frame = pd.DataFrame({"k_f": [1.0, 2.0], "M_s": [800.0, 900.0]})
    for given in (frame, Samples({"k_f": [1.0, 2.0], "M_s": [800.0, 900.0]})):
        t = run_table(given, NAMES)
        assert t.kind == "samples" and t.n == 2 and t.columns["M_s"].tolist() == [800.0, 900.0]


def test_seeded_designs_repeat_stay_in_their_box_and_the_hypercube_fills_every_stratum():
    bounds = {"k_f": (10000.0, 20000.0), "c_f": (200.0, 800.0)}
    for kind in (Uniform, LatinHypercube):
        a, b, c = (kind(bounds, n=50, seed=s).columns() for s in (3, 3, 4))
        assert all(np.array_equal(a[k], b[k]) for k in bounds) and not np.array_equal(a["k_f"], c["k_f"])
        for k, (lo, hi) in bounds.items():
            assert np.all((a[k] >= lo) & (a[k] <= hi))
    lhs = LatinHypercube(bounds, n=40, seed=1).columns()
    for k, (lo, hi) in bounds.items():                   # one sample in each of the 40 equal strata
        strata = np.floor((lhs[k] - lo) / (hi - lo) * 40).astype(int)
        assert sorted(strata) == list(range(40))
    z = Normal({"M_s": (876.0, 40.0)}, n=20000, seed=2).columns()["M_s"]
    assert abs(z.mean() - 876.0) < 4 * 40.0 / np.sqrt(z.size) and abs(z.std() / 40.0 - 1) < 0.03


@pytest.mark.parametrize("make, match", [
    (lambda: Uniform({"k_f": (1.0, 2.0)}, n=-3, seed=0), "`n` must be a positive integer"),
    (lambda: LatinHypercube({"k_f": (1.0, 2.0)}, n=0, seed=0), "`n` must be a positive integer"),
    (lambda: Uniform({"k_f": (1.0, 2.0)}, n=True, seed=0), "`n` must be a positive integer"),
    (lambda: Uniform({"k_f": (2.0, 1.0)}, n=3, seed=0), "must be below"),
    (lambda: Normal({"k_f": (1.0, 0.0)}, n=3, seed=0), "standard deviation must be positive"),
    (lambda: Uniform({}, n=3, seed=0), "non-empty mapping"),
    (lambda: Uniform({"k_f": (1.0, 2.0)}, n=3, seed=-1), "`seed`"),
    (lambda: Samples({"k_f": [1.0], "c_f": [1.0, 2.0]}), "one length"),
    (lambda: Samples({"k_f": []}), "no rows"),
    (lambda: run_table({"k_f": [], "c_f": [1.0]}, NAMES), r"params\['k_f'\]`: the grid axis has no values"),
    (lambda: run_table({"k_f": ["soft"]}, NAMES), "must be numbers"),
    (lambda: run_table({"k_f": [1.0, np.nan]}, NAMES), "must be finite"),
    (lambda: run_table({"k_f": np.ones(MAX_RUNS // 10), "c_f": np.ones(11)}, NAMES), "more than"),
])
def test_designs_refuse_bad_input(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


# --------------------------------------------------------------------------- validation before any run
def _counting():
    calls = []

    def peak(result):
        calls.append(1)
        return float(np.max(np.abs(result["F_a"])))
    return calls, peak


@needs_compiler
@pytest.mark.parametrize("kwargs, match", [
    ({"params": {"k_ff": [1e4]}}, r"unknown parameter 'k_ff'; did you mean 'k_f'\?"),
    ({"params": {}}, "empty grid"),
    ({"params": {"k_f": []}}, "no values"),
    ({"params": pd.DataFrame({"k_f": []})}, "no rows"),
    ({"params": {"k_f": [1e4]}, "metrics": ["peak_farce"]}, "unknown metric 'peak_farce'"),
    ({"params": {"k_f": [1e4]}, "metrics": ["J1", "J1"]}, "names a metric twice"),
    ({"params": {"k_f": [1e4]}, "metrics": []}, "is empty"),
    ({"params": {"k_f": [1e4]}, "metrics": {"x": sw.Reduction(("x",), len, outputs=("F_nowhere",))}},
     r"read \['F_nowhere'\]"),
    ({"params": {"k_f": [1e4]}, "chunk": 0}, "`chunk` must be a positive integer"),
    ({"params": {"k_f": [1e4]}, "client": "tcp://127.0.0.1:8786"}, "must be a distributed.Client"),
    ({"params": {"k_f": [1e4]}, "max_stepz": 3}, "does not take 'max_stepz'"),
    ({"params": {"k_f": [1e4]}, "base": {"k_f": np.inf}}, "must be finite"),
    ({"params": [1e4]}, "must be a grid"),
])
def test_bad_input_is_one_error_before_any_run(kwargs, match):
    calls, peak = _counting()
    kwargs.setdefault("metrics", {"peak": peak})
    with pytest.raises(ParameterError, match=match):
        _sweep(**kwargs)
    assert calls == []


@needs_compiler
def test_a_metric_that_is_not_registered_says_what_is():
    with pytest.raises(ParameterError, match="known: peak_force, J1, J2, J3, J4"):
        _sweep({"k_f": [1e4]}, metrics=["J5"])


# --------------------------------------------------------------------------- the embedded path
@needs_compiler
def test_each_row_is_its_simulation_measured_by_the_thesis_metrics():
    from modelgen.simulation import simulate

    grid = {"k_f": [11000.0, 16000.0], "M_s": [850.0, 900.0]}
    frame = _sweep(grid, chunk=3)
    assert list(frame.columns) == ["k_f", "M_s", *QUANTITIES, "status", "message"]
    assert frame.index.name == "run" and frame.index.tolist() == [0, 1, 2, 3]
    assert (frame["status"] == "ok").all() and (frame["message"] == "").all()
    for run, row in frame.iterrows():
        params = APPENDIX_A.defaults().replace(k_f=row["k_f"], M_s=row["M_s"])
        ref = table_entries(simulate("vehicle7dof", CASE.road, CASE.t_end, dt=DT, params=params), params)
        # the sweep runs its chunks through the batch kernel: the scalar loop's numbers, bit for bit
        assert [row[q] for q in QUANTITIES] == [ref[q] for q in QUANTITIES]
    assert frame.attrs["design"] == "grid" and frame.attrs["units"]["k_f"] == "N/m"
    assert frame.attrs["units"]["peak_force"] == "N" and frame.attrs["where"] == "embedded"


@needs_compiler
def test_an_initial_state_is_every_run_s_as_simulate_takes_it_and_a_wrong_one_is_refused_before_any_run(
        monkeypatch):
    from modelgen.errors import ShapeError
    from modelgen.simulation import simulate

    x0 = np.zeros(18)
    x0[4], x0[0] = 0.02, 0.05                     # the body 2 cm up and rolling: released at t = 0
    grid = {"k_f": [11000.0, 13000.0, 16000.0, 18000.0]}
    calls, real = [], sw._run_grouped
    monkeypatch.setattr(sw, "_run_grouped",
                        lambda problems, stop=None: calls.append(len(problems)) or real(problems, stop))
    frame = _sweep(grid, x0=x0)
    assert calls == [4], "the four runs were not one kernel call"
    at_rest = _sweep(grid)
    assert (frame["status"] == "ok").all() and frame.attrs["x0"] == x0.tolist() and frame.attrs["xc0"] is None
    for run, row in frame.iterrows():
        params = APPENDIX_A.defaults().replace(k_f=row["k_f"])
        ref = table_entries(simulate("vehicle7dof", CASE.road, CASE.t_end, dt=DT, params=params, x0=x0), params)
        assert [row[q] for q in QUANTITIES] == [ref[q] for q in QUANTITIES]
        assert row["peak_force"] != at_rest.loc[run, "peak_force"]
    calls, peak = _counting()
    with pytest.raises(ShapeError, match="x0"):
        _sweep(grid, x0=np.zeros(3), metrics={"peak": peak})
    with pytest.raises(ParameterError, match="x0"):
        _sweep(grid, x0=np.full(18, np.nan), metrics={"peak": peak})
    assert calls == []


def _raises_on_soft_springs(result, params):
    if params["k_f"] < 11000:
        raise ZeroDivisionError("the metric divided by zero")
    return float(np.max(np.abs(result["F_a"])))


@needs_compiler
def test_failing_runs_are_rows_with_their_error_and_the_other_runs_are_kept():
    grid = {"k_f": [10000.0, 14000.0], "c_f": [-1.0, 500.0], "k_t": [240000.0, 1e12]}
    metrics = {"peak": lambda r: float(np.max(np.abs(r["F_a"]))),
               "odd": sw.Reduction(("odd",), _raises_on_soft_springs, with_params=True)}
    frame = _sweep(grid, metrics=metrics, chunk=2)
    refused = frame["c_f"] < 0
    blown = ~refused & (frame["k_t"] > 1e9)
    odd = ~refused & ~blown & (frame["k_f"] < 11000)
    assert (frame.loc[refused, "status"] == "ParameterError").all()
    assert frame.loc[refused, "message"].str.contains("parameter 'c_f' must be non-negative").all()
    # a tyre of 1e12 N/m puts RK4 outside its stability region at this step: refused before it runs, its own row
    assert (frame.loc[blown, "status"] == "ParameterError").all()
    assert frame.loc[blown, "message"].str.contains("outside the stability region").all()
    assert (frame.loc[odd, "status"] == "ZeroDivisionError").all()
    good = ~(refused | blown | odd)
    assert good.sum() == 1 and (frame.loc[good, "status"] == "ok").all()
    assert frame.loc[~good, "peak"].isna().all() and frame.loc[good, "peak"].notna().all()
    alone = _sweep({"k_f": [14000.0], "c_f": [500.0], "k_t": [240000.0]}, metrics=metrics)
    assert frame.loc[good, "peak"].tolist() == alone["peak"].tolist()


@needs_compiler
def test_threaded_chunks_measure_every_run_in_the_calling_thread_as_a_serial_chunk_does(monkeypatch):
    # 40 sets of which some fail (a negative damper is refused, a stiff tyre fails the step check, a metric
    # raises): the threads' table, measured by done in this thread, against every chunk run in one thread
    rng = np.random.default_rng(3)
    grid = Samples({"k_f": rng.uniform(9000, 20000, 40), "c_f": np.where(np.arange(40) % 9 == 4, -1.0, 500.0),
                    "k_t": np.where(np.arange(40) % 11 == 7, 1e12, 240000.0)})
    odd = {"peak": lambda r: float(np.max(np.abs(r["F_a"]))),
           "odd": sw.Reduction(("odd",), _raises_on_soft_springs, with_params=True)}
    callers = set()
    real_row = sw._Job.row

    def row(self, result, p):
        callers.add(threading.current_thread())
        return real_row(self, result, p)

    monkeypatch.setattr(sw._Job, "row", row)
    threaded = [_sweep(grid, metrics=m, workers=2, chunk=20) for m in (None, odd)]    # the five, and a failing one
    assert callers == {threading.current_thread()}
    real = sw._run_chunk
    monkeypatch.setattr(sw, "_run_chunk", lambda job, idx, threads=None: real(job, idx, None))
    serial = [_sweep(grid, metrics=m, workers=2, chunk=20) for m in (None, odd)]
    assert set(threaded[0]["status"]) == {"ok", "ParameterError"}
    assert set(threaded[1]["status"]) == {"ok", "ParameterError", "ZeroDivisionError"}
    for a, b in zip(threaded, serial):
        pd.testing.assert_frame_equal(a, b, check_exact=True)


@needs_compiler
def test_a_list_of_roads_runs_every_set_on_every_road():
    step = road_case("step", t_end=1.0)
    frame = sw.sweep("vehicle7dof", [CASE.road, step.road], 1.0, dt=DT, params={"k_f": [1e4, 2e4]})
    assert frame["road"].tolist() == [0, 0, 1, 1] and frame["k_f"].tolist() == [1e4, 2e4, 1e4, 2e4]
    again = sw.sweep("vehicle7dof", step.road, 1.0, dt=DT, params={"k_f": [1e4, 2e4]})
    assert frame["J2"].tolist()[2:] == again["J2"].tolist()


@needs_compiler
def test_the_table_is_written_to_parquet_with_its_attrs(tmp_path):
    path = tmp_path / "runs.parquet"
    frame = _sweep(LatinHypercube({"k_f": (1e4, 2e4)}, n=5, seed=1), out=path)
    back = pd.read_parquet(path)
    pd.testing.assert_frame_equal(back, frame, check_index_type=False)
    assert back.attrs["metrics"] == list(QUANTITIES)
    assert [p.name for p in tmp_path.iterdir()] == ["runs.parquet"]          # no temporary file left
    with pytest.raises(ParameterError, match="does not exist"):
        _sweep({"k_f": [1e4]}, out=tmp_path / "nowhere" / "x.parquet")


def test_without_pandas_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"modelgen\[distributed\]"):
        _sweep({"k_f": [1e4]})


def test_the_registry_keeps_one_function_per_name():
    assert sw.DEFAULT_METRICS[:5] == list(QUANTITIES)
    assert sw.register_metrics(sweep_metrics.THESIS_METRICS, default=True) is sweep_metrics.THESIS_METRICS
    assert sw.DEFAULT_METRICS.count("J1") == 1
    with pytest.raises(ParameterError, match="'J1' is already registered"):
        sw.register_metrics(sw.Reduction(("J1",), len))


class _FakeClient:
    """Enough of a Client for :func:`sweep` to take the cluster path; :func:`run_chunks` is replaced."""

    scheduler = SimpleNamespace(address="fake://scheduler")

    def submit(self, *args, **kwargs):
        raise AssertionError("run_chunks is replaced in this test")

    def nthreads(self):
        return {"w": 1}


@needs_compiler
def test_a_chunk_that_runs_twice_counts_once(monkeypatch):
    """A lost worker's chunk runs again: its second result (or a late failure) changes nothing."""
    def twice(client, task, job, chunks, on_done):
        for idx in chunks:
            first = task(job, idx)
            on_done(idx, first)
            on_done(idx, [([-1.0] * 5, "ok", "")] * len(idx))
            on_done(idx, RuntimeError("lost"))

    monkeypatch.setattr(cl, "run_chunks", twice)
    grid = {"k_f": [1e4, 1.5e4, 2e4]}
    frame = _sweep(grid, client=_FakeClient(), chunk=2)
    assert frame.index.tolist() == [0, 1, 2] and (frame["status"] == "ok").all()
    pd.testing.assert_frame_equal(frame, _sweep(grid, chunk=2), check_exact=True)


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_that_does_not_answer_is_a_clear_error_within_the_timeout():
    pytest.importorskip("distributed", reason="needs modelgen[distributed]")
    address = f"tcp://127.0.0.1:{_free_port()}"
    start = time.perf_counter()
    with pytest.raises(ParameterError, match=f"no Dask scheduler answered at '{address}' within 1 s"):
        cl.connect(address, timeout=1)
    assert time.perf_counter() - start < 6
    with pytest.raises(ParameterError, match="not a scheduler address"):
        cl.connect("nowhere", timeout=1)


# --------------------------------------------------------------------------- the thesis's vehicles
@needs_compiler
def test_a_vehicle_case_runs_as_its_tables_do_with_the_controller_held_fixed():
    from modelgen.thesis.vehicle_sweep import vehicle_case
    from modelgen.thesis.vehicles import vehicle

    case = vehicle_case(2, "bump")
    v2 = vehicle(2)
    assert case.method == "linear" and case.controller is v2.controller and case.base == v2.params
    frame = case.sweep({"k_f": [v2.params["k_f"]]})
    ref = table_entries(v2.simulate(case.disturbance, case.t_end), v2.params)
    assert [frame.loc[0, q] for q in QUANTITIES] == [ref[q] for q in QUANTITIES]
    assert frame.attrs["controller"].startswith("held fixed") and frame.attrs["vehicle"] == 2
    assert vehicle_case(7).method == "rk4" and vehicle_case(7).model == "vehicle7dof_onoff"
    with pytest.raises(ParameterError, match="unknown vehicle 9"):
        vehicle_case(9)


# --------------------------------------------------------------------------- the command
def _main(capsys, *args):
    from modelgen.cli import main
    code = main(["sweep", "params", *args])
    return code, capsys.readouterr()


@needs_compiler
def test_the_command_sweeps_a_grid_and_samples(capsys, tmp_path):
    code, out = _main(capsys, "--vehicle", "6", "--grid", "k_f=10000:20000:3", "--grid", "c_f=400,800",
                      "--format", "json", "--out", str(tmp_path / "g.parquet"), "--figure", str(tmp_path / "g.png"))
    assert code == 0, out.err
    data = json.loads(out.out)
    assert data["runs"] == 6 and data["failed"] == 0 and data["parameters"] == ["k_f", "c_f"]
    assert [r["k_f"] for r in data["records"]] == [1e4, 1e4, 1.5e4, 1.5e4, 2e4, 2e4]
    assert pd.read_parquet(tmp_path / "g.parquet")["J1"].tolist() == [r["J1"] for r in data["records"]]
    assert (tmp_path / "g.png").stat().st_size > 10_000
    code, out = _main(capsys, "--vehicle", "5", "--samples", "4", "--seed", "2", "--vary", "k_f=10%",
                      "--vary", "M_s=850:900", "--metric", "J2", "--no-progress")
    assert code == 0, out.err
    assert "LatinHypercube(k_f 11232..13728, M_s 850..900; n=4, seed=2)" in out.out
    assert "4 runs" in out.out and "0 failed" in out.out and out.err == ""


@needs_compiler
def test_the_command_s_initial_state_is_the_api_s_by_state_name(capsys):
    from modelgen.simulation import load
    from modelgen.thesis.vehicle_sweep import vehicle_case

    code, out = _main(capsys, "--vehicle", "7", "--grid", "k_f=12000,14000,16000", "--x0", "z=0.02",
                      "--x0", "phi=0.01", "--format", "json", "--no-progress")
    assert code == 0, out.err
    data = json.loads(out.out)
    case = vehicle_case(7)
    names = list(load(case.model).state_names)
    x0 = np.zeros(len(names))
    x0[names.index("z")], x0[names.index("phi")] = 0.02, 0.01
    frame = case.sweep({"k_f": [12000.0, 14000.0, 16000.0]}, x0=x0, progress=False)
    assert data["x0"] == dict(zip(names, x0.tolist()))
    assert [r["peak_force"] for r in data["records"]] == frame["peak_force"].tolist()
    code, out = _main(capsys, "--vehicle", "7", "--grid", "k_f=12000", "--x0", "z=0.02", "--x0", "phi=0",
                      "--no-progress")
    assert code == 0 and "initial state: z = 0.02, phi = 0.0; the others 0" in out.out
    # vehicle 2 runs by the linear method, on the numpy model: its states by the same names
    code, out = _main(capsys, "--vehicle", "2", "--grid", "k_f=12000", "--x0", "z=0.02", "--format", "json",
                      "--no-progress")
    assert code == 0, out.err
    lifted = vehicle_case(2).sweep({"k_f": [12000.0]}, x0=x0 * (np.array(names) == "z"), progress=False)
    at_rest = vehicle_case(2).sweep({"k_f": [12000.0]}, progress=False)
    assert json.loads(out.out)["records"][0]["J1"] == lifted.loc[0, "J1"] != at_rest.loc[0, "J1"]


@needs_compiler
def test_the_command_measures_a_signal_metric_of_any_state_or_output(capsys):
    code, out = _main(capsys, "--vehicle", "5", "--grid", "k_f=12000,16000", "--metric", "peak:z", "--metric",
                      "rms:F_a", "--format", "json", "--no-progress")
    assert code == 0, out.err
    from modelgen.thesis.vehicle_sweep import vehicle_case
    frame = vehicle_case(5).sweep({"k_f": [12000.0, 16000.0]}, metrics=["peak:z", "rms:F_a"], progress=False)
    records = json.loads(out.out)["records"]
    assert [r["peak:z"] for r in records] == frame["peak:z"].tolist() and min(frame["peak:z"]) > 1e-3
    assert [r["rms:F_a"] for r in records] == frame["rms:F_a"].tolist()


@needs_compiler
def test_the_command_s_initial_controller_state_is_the_api_s_by_state_name(capsys):
    """``--xc0`` sets the observer's estimates (vehicle 4): the API's sweep with that ``xc0``, and not the one at rest."""
    from modelgen.thesis.vehicle_sweep import vehicle_case

    code, out = _main(capsys, "--vehicle", "4", "--grid", "k_f=12000,16000", "--xc0", "z'_hat=0.02",
                      "--xc0", "phi'_hat=-0.01", "--format", "json", "--no-progress")
    assert code == 0, out.err
    data = json.loads(out.out)
    case = vehicle_case(4)
    names = list(case.controller.state_names)
    xc0 = np.zeros(len(names))
    xc0[names.index("z'_hat")], xc0[names.index("phi'_hat")] = 0.02, -0.01
    grid = {"k_f": [12000.0, 16000.0]}
    frame = case.sweep(grid, xc0=xc0, progress=False)
    at_rest = case.sweep(grid, progress=False)
    assert data["xc0"] == dict(zip(names, xc0.tolist())) and data["x0"] is None
    assert [r["J1"] for r in data["records"]] == frame["J1"].tolist()
    assert frame["J1"].tolist() != at_rest["J1"].tolist()
    code, out = _main(capsys, "--vehicle", "4", "--grid", "k_f=12000", "--xc0", "z'_hat=0.02", "--no-progress")
    assert code == 0 and "initial controller state: z'_hat = 0.02; the others 0" in out.out


@needs_compiler
@pytest.mark.parametrize("args, match", [
    (("--vehicle", "5"), "nothing to sweep"),
    (("--vehicle", "5", "--samples", "-3", "--vary", "k_f=10%"), "--samples must be a positive number"),
    (("--vehicle", "5", "--samples", "3"), "needs at least one --vary"),
    (("--vehicle", "5", "--grid", "k_f=1:2"), "expected NAME=LO:HI:N"),
    (("--vehicle", "5", "--grid", "k_f=1:2:0"), "N must be a positive integer"),
    (("--vehicle", "5", "--grid", "kf=1:2:3"), "unknown parameter 'kf'"),
    (("--vehicle", "5", "--grid", "k_f=1:2:3", "--samples", "3"), "either --grid"),
    (("--vehicle", "5", "--samples", "3", "--vary", "k_f=1:2", "--design", "normal"), "normal design takes"),
    (("--vehicle", "5", "--grid", "k_f=1e4", "--metric", "J9"), "unknown metric 'J9'"),
    (("--vehicle", "9", "--grid", "k_f=1e4"), "unknown vehicle 9"),
    (("--vehicle", "5", "--grid", "k_f=1e4", "--x0", "zz=0.01"), "no state 'zz'; did you mean 'z'?"),
    (("--vehicle", "5", "--grid", "k_f=1e4", "--x0", "z=up"), "--x0 z: 'up' is not a number"),
    (("--vehicle", "5", "--grid", "k_f=1e4", "--x0", "z=inf"), "--x0 z: 'inf' is not finite"),
    (("--vehicle", "5", "--grid", "k_f=1e4", "--x0", "z=1", "--x0", "z=2"), "'z' is given twice"),
    (("--vehicle", "5", "--grid", "k_f=1e4", "--x0", "z"), "expected NAME=SPEC"),
    (("--vehicle", "5", "--grid", "k_f=1e4", "--xc0", "z_hat=0.01"), "vehicle 5 (on/off dampers"),
    (("--vehicle", "1", "--grid", "k_f=1e4", "--xc0", "z_hat=0.01"), "vehicle 1 (passive suspension) has no controller states"),
    (("--vehicle", "4", "--grid", "k_f=1e4", "--xc0", "z=0.01"), "--xc0: the controller has no state 'z'"),
    (("--vehicle", "4", "--grid", "k_f=1e4", "--xc0", "zd_hat=x"), "--xc0 zd_hat: 'x' is not a number"),
    (("--vehicle", "4", "--grid", "k_f=1e4", "--xc0", "zd_hat=1", "--xc0", "zd_hat=2"), "'zd_hat' is given twice"),
])
def test_the_command_refuses_bad_input_in_one_line(capsys, args, match):
    code, out = _main(capsys, *args)
    assert code == 2 and len(out.err.strip().splitlines()) == 1 and match in out.err


#: A user's file of models for ``--model FILE.py:FACTORY``: a quarter car on the road (its road height a state), a
#: seat without road inputs, and the quarter car again under a registered model's name.
OWN_MODELS = '''
import sympy as sp
from modelgen import Catalogue, Model, ParameterSpec


def quarter(name="own_quarter"):
    cat = Catalogue("quarter", [ParameterSpec("m_s", 300.0, "kg", "positive", "body"),
                                ParameterSpec("m_u", 40.0, "kg", "positive", "wheel"),
                                ParameterSpec("k_s", 2e4, "N/m", "positive", "spring"),
                                ParameterSpec("c_s", 1500.0, "N s/m", "positive", "damper"),
                                ParameterSpec("k_t", 2e5, "N/m", "positive", "tyre")])
    m_s, m_u, k_s, c_s, k_t = cat.symbols
    z_s, v_s, z_u, v_u, z_r, w = sp.symbols("z_s v_s z_u v_u z_r w", real=True)
    f = k_s * (z_u - z_s) + c_s * (v_u - v_s)
    return Model(name, (z_s, v_s, z_u, v_u, z_r), (), (w,), [v_s, f / m_s, v_u, (k_t * (z_r - z_u) - f) / m_u, w],
                 cat, outputs={"travel": z_u - z_s})


def seat():
    cat = Catalogue("seat", [ParameterSpec("m", 80.0, "kg", "positive", "occupant"),
                             ParameterSpec("k", 25000.0, "N/m", "positive", "spring"),
                             ParameterSpec("c", 900.0, "N s/m", "positive", "damper")])
    m, k, c = cat.symbols
    z, v = sp.symbols("z v", real=True)
    return Model("own_seat", (z, v), (), (), [v, (-k * z - c * v) / m], cat)


def impostor():
    return quarter("vehicle7dof")


def on_floor():
    cat = Catalogue("floor", [ParameterSpec("m", 80.0, "kg", "positive", "occupant"),
                              ParameterSpec("k", 25000.0, "N/m", "positive", "spring")])
    m, k = cat.symbols
    z, v, w = sp.symbols("z v w", real=True)
    return Model("own_floor", (z, v), (), (w,), [v, k * (w - z) / m], cat)
'''


@pytest.fixture(scope="module")
def own_models(tmp_path_factory):
    path = tmp_path_factory.mktemp("own") / "own_models.py"
    path.write_text(OWN_MODELS)
    return path


@needs_compiler
def test_the_command_sweeps_a_model_of_one_s_own_as_the_api_does_on_the_thesis_s_bump(capsys, own_models):
    from modelgen.symbolic.factories import model_from_spec

    code, out = _main(capsys, "--model", f"{own_models}:quarter", "--grid", "c_s=800,1500,3000", "--metric",
                      "peak:z_s", "--metric", "rms:travel", "--format", "json", "--no-progress")
    assert code == 0, out.err
    data = json.loads(out.out)
    bump = road_case("bump")                     # the default road, and its length; the step 1 ms
    frame = sw.sweep(model_from_spec(f"{own_models}:quarter"), bump.road, bump.t_end, dt=1e-3,
                     params={"c_s": [800.0, 1500.0, 3000.0]}, metrics=["peak:z_s", "rms:travel"], progress=False)
    assert data["vehicle"] is None and data["model"] == "own_quarter" and data["road"] == "bump"
    assert (data["method"], data["dt"], data["t_end"]) == ("rk4", 1e-3, bump.t_end)
    for metric in ("peak:z_s", "rms:travel"):
        assert [r[metric] for r in data["records"]] == frame[metric].tolist()
    assert frame["peak:z_s"].is_monotonic_decreasing and min(frame["peak:z_s"]) > 0.04   # the body rides the bump
    code, out = _main(capsys, "--model", f"{own_models}:quarter", "--samples", "3", "--vary", "k_s=10%",
                      "--metric", "final:z_s", "--road", "step", "--no-progress")
    assert code == 0, out.err
    assert "Parameter sweep: model own_quarter (from " in out.out and "on the step" in out.out
    assert "LatinHypercube(k_s 18000..22000; n=3, seed=0)" in out.out and "0 failed" in out.out


@needs_compiler
def test_the_command_sweeps_a_model_without_road_inputs_from_a_state_against_the_closed_form(capsys, own_models):
    """The seat has no road inputs: it runs with none, from ``--x0``, for ``--t-end``; its state at the end is the
    damped oscillator's closed form."""
    t_end, z0 = 0.3, 0.05
    code, out = _main(capsys, "--model", f"{own_models}:seat", "--grid", "c=300,900", "--metric", "final:z",
                      "--metric", "final:v", "--x0", f"z={z0}", "--t-end", str(t_end), "--format", "json",
                      "--no-progress")
    assert code == 0, out.err
    data = json.loads(out.out)
    assert data["road"] == "none" and data["t_end"] == t_end and data["x0"] == {"z": z0, "v": 0.0}
    m, k = 80.0, 25000.0
    for record in data["records"]:
        zeta_wn, wn = record["c"] / (2 * m), np.sqrt(k / m)
        wd = np.sqrt(wn ** 2 - zeta_wn ** 2)
        z = z0 * np.exp(-zeta_wn * t_end) * (np.cos(wd * t_end) + zeta_wn / wd * np.sin(wd * t_end))
        v = -z0 * wn ** 2 / wd * np.exp(-zeta_wn * t_end) * np.sin(wd * t_end)
        # RK4 at 1 ms: (wn dt)^5 / 120 a step, 300 steps, about 1e-9 of z0
        assert abs(record["final:z"] - z) < 1e-7 * z0 and abs(record["final:v"] - v) < 1e-7 * z0 * wn
        assert abs(z) > 1e-3 * z0                 # not a state that has decayed to nothing


@pytest.mark.parametrize("args, match", [
    (("--grid", "c=1,2", "--metric", "peak:z"), "--t-end: model 'own_seat' runs with no road"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--x0", "z=0.05", "--t-end", "1", "--method", "rk5"),
     "--method: unknown method 'rk5'"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--road", "none"), "--road none needs --t-end S"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--road", "bump"), "model 'own_seat' has no road inputs; use --road none"),
    (("--grid", "c=1,2"), "--model: name the metrics to measure, --metric peak:NAME"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--t-end", "1", "--gains", "thesis"), "--gains applies to the thesis's"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--t-end", "1", "--xc0", "z=1"), "--xc0 applies to the thesis's"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--t-end", "-1"), "--t-end must be a positive number of seconds"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--t-end", "1", "--dt", "nan"), "--dt must be a positive number"),
    (("--grid", "c=1,2", "--metric", "peak:zz", "--t-end", "1"), "read ['zz'], which model 'own_seat' does not have"),
    (("--grid", "k_s=1,2", "--metric", "peak:z", "--t-end", "1"), "unknown parameter 'k_s'"),
    (("--grid", "c=1,2", "--metric", "peak:z", "--t-end", "1", "--method", "rk5"), "--method: unknown method 'rk5'"),
])
def test_the_command_refuses_bad_input_for_a_model_of_one_s_own_in_one_line(capsys, own_models, args, match):
    code, out = _main(capsys, "--model", f"{own_models}:seat", *args)
    lines = [line for line in out.err.splitlines() if not line.startswith("modelgen: compiling")]   # (first use)
    assert code == 2 and len(lines) == 1 and match in lines[0], out.err


def test_the_command_runs_a_model_whose_road_input_is_a_height_with_no_road_and_refuses_a_road_for_it(capsys,
                                                                                                   own_models):
    """A road gives the rates of the heights: a model whose input is the floor's height itself runs with no road by
    default, and a road is refused saying to use --road none (the API's advice, a SampledInput, is no command)."""
    code, out = _main(capsys, "--model", f"{own_models}:on_floor", "--grid", "k=2e4,3e4", "--metric", "final:z",
                      "--x0", "z=0.01", "--t-end", "0.1", "--format", "json", "--no-progress")
    assert code == 0, out.err
    data = json.loads(out.out)
    assert data["road"] == "none" and data["failed"] == 0
    for record in data["records"]:                    # z'' = -k z / m from z = 0.01 at rest
        assert record["final:z"] == pytest.approx(0.01 * np.cos(np.sqrt(record["k"] / 80.0) * 0.1), rel=1e-6)
    code, out = _main(capsys, "--model", f"{own_models}:on_floor", "--grid", "k=2e4", "--metric", "final:z",
                      "--road", "bump")
    assert code == 2 and "are not the rates of road-height states that integrate them" in out.err
    assert "use --road none" in out.err


@pytest.mark.parametrize("args, match", [
    (("--vehicle", "1", "--grid", "k_f=1e4", "--dt", "0.001"), "--dt: vehicle 1 runs as its tables do"),
    (("--vehicle", "1", "--grid", "k_f=1e4", "--t-end", "2"), "--t-end: vehicle 1 runs as its tables do"),
    (("--vehicle", "1", "--grid", "k_f=1e4", "--method", "rk4"), "--method: vehicle 1 runs as its tables do"),
    (("--vehicle", "1", "--grid", "k_f=1e4", "--road", "none"), "the thesis's vehicles run on its bump or its step"),
    (("--grid", "k_f=1e4",), "one of the arguments --vehicle --model is required"),
    (("--vehicle", "1", "--model", "vehicle7dof", "--grid", "k_f=1e4",), "not allowed with argument --vehicle"),
])
def test_the_command_keeps_a_vehicle_s_settings_and_takes_one_of_vehicle_or_model(capsys, args, match):
    code, out = _main(capsys, *args)
    assert code == 2 and match in out.err.strip().splitlines()[-1], out.err


def test_the_command_says_when_no_scheduler_answers(capsys):
    pytest.importorskip("distributed", reason="needs modelgen[distributed]")
    address = f"tcp://127.0.0.1:{_free_port()}"
    code, out = _main(capsys, "--vehicle", "5", "--grid", "k_f=1e4", "--scheduler", address,
                      "--connect-timeout", "1")
    assert code == 2 and f"no Dask scheduler answered at '{address}' within 1 s" in out.err


# --------------------------------------------------------------------------- the figure
@needs_compiler
def test_one_call_draws_a_heat_map_a_line_or_a_pair_plot(tmp_path):
    from modelgen.report.sweep_figures import sweep_figure

    grid = _sweep({"k_f": [1e4, 1.5e4, 2e4], "c_f": [300.0, 600.0]}, metrics=["peak_force", "J2"])
    line = _sweep({"k_f": [1e4, 1.5e4, 2e4]}, metrics=["J2"])
    samples = _sweep(Uniform({"k_f": (1e4, 2e4), "c_f": (300, 600), "M_s": (800, 900)}, n=12, seed=0),
                     metrics=["J2"])
    for frame, name in ((grid, "grid"), (line, "line"), (samples, "pairs")):
        path = sweep_figure(frame, "J2", tmp_path / f"{name}.png")
        assert path.stat().st_size > 10_000
    with pytest.raises(ParameterError, match="unknown `metric` 'J7'"):
        sweep_figure(grid, "J7", tmp_path / "x.png")
    with pytest.raises(ParameterError, match="is a parameter"):
        sweep_figure(grid, "k_f", tmp_path / "x.png")
    with pytest.raises(ParameterError, match="pass `parameters=`"):
        sweep_figure(pd.DataFrame(grid), "J2", tmp_path / "x.png")
    assert sweep_figure(pd.DataFrame(grid), "J2", tmp_path / "y.png", parameters=["k_f", "c_f"]).exists()


# --------------------------------------------------------------------------- on a Dask cluster
class _WorkerCache:
    """A worker plugin: each worker builds into a cache of its own, ``root/<worker name>``."""

    name = "modelgen-worker-cache"

    def __init__(self, root):
        self.root = str(root)

    def setup(self, worker):
        os.environ["MODELGEN_CACHE"] = os.path.join(self.root, str(worker.name))


class _KillOnce:
    """A metric that kills its own worker process once, after ``after`` runs anywhere (files mark it)."""

    def __init__(self, folder, after):
        self.count, self.marker, self.after = str(folder / "count"), str(folder / "killed"), after

    def __call__(self, result):
        with open(self.count, "a") as fh:
            fh.write("x")
        if os.path.getsize(self.count) >= self.after:
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pass
            else:
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                os._exit(1)                      # the worker process dies mid-chunk
        return float(np.max(np.abs(result["F_a"])))


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    distributed = pytest.importorskip("distributed", reason="needs modelgen[distributed]")
    import cloudpickle
    from distributed.diagnostics.plugin import WorkerPlugin

    cloudpickle.register_pickle_by_value(sys.modules[__name__])    # the plugin and metrics travel by value
    root = tmp_path_factory.mktemp("worker-caches")
    plugin = type("WorkerCache", (_WorkerCache, WorkerPlugin), {})(root)
    try:
        with cl.kept_environment():         # the nannies' variables stay theirs (a killed worker sets them again)
            local = distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                             dashboard_address=None)
            try:
                client = distributed.Client(local, set_as_default=False)
                try:
                    client.register_plugin(plugin)
                    yield client, root
                finally:
                    client.close()
            finally:
                local.close()
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def test_kept_environment_gives_back_added_changed_and_removed_variables_and_leaves_the_others(monkeypatch):
    monkeypatch.setenv("MODELGEN_TEST_KEPT", "before")
    monkeypatch.setenv("MODELGEN_TEST_GONE", "there")
    monkeypatch.delenv("MODELGEN_TEST_NEW", raising=False)
    monkeypatch.setenv("MODELGEN_TEST_OTHER", "before")
    names = ("MODELGEN_TEST_KEPT", "MODELGEN_TEST_GONE", "MODELGEN_TEST_NEW")
    before = dict(os.environ)
    with pytest.raises(RuntimeError, match="inside"):
        with cl.kept_environment(names):
            os.environ["MODELGEN_TEST_KEPT"] = "changed"
            os.environ["MODELGEN_TEST_NEW"] = "added"
            del os.environ["MODELGEN_TEST_GONE"]
            os.environ["MODELGEN_TEST_OTHER"] = "changed on purpose"
            raise RuntimeError("inside")
    assert dict(os.environ) == dict(before, MODELGEN_TEST_OTHER="changed on purpose")


def test_the_nanny_variables_are_dask_s_own():
    dask = pytest.importorskip("dask", reason="needs modelgen[distributed]")
    pytest.importorskip("distributed", reason="needs modelgen[distributed]")
    assert {"OPENBLAS_NUM_THREADS", "PYTHONHASHSEED"} <= set(cl.nanny_variables())
    # a variable the user's Dask configuration adds is one the nanny sets too: taken from there, not from a list
    extra = dict(dask.config.get("distributed.nanny.pre-spawn-environ"), MODELGEN_TEST_NANNY_VARIABLE="1")
    with dask.config.set({"distributed.nanny.pre-spawn-environ": extra}):
        assert "MODELGEN_TEST_NANNY_VARIABLE" in cl.nanny_variables()
    assert "MODELGEN_TEST_NANNY_VARIABLE" not in cl.nanny_variables()


@pytest.mark.slow
def test_a_local_cluster_gives_its_workers_one_blas_thread_and_leaves_this_process_environment_alone(monkeypatch):
    """Dask's nanny sets OPENBLAS_NUM_THREADS=1 (and more) in the process that starts it; processes started
    later would inherit it and round their BLAS sums differently from this one."""
    pytest.importorskip("distributed", reason="needs modelgen[distributed]")
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "MALLOC_TRIM_THRESHOLD_"):
        monkeypatch.delenv(name, raising=False)
    before = dict(os.environ)
    cluster, client = cl.local_cluster(1)
    try:
        assert dict(os.environ) == before
        seen = list(client.run(lambda: os.environ.get("OPENBLAS_NUM_THREADS")).values())
        assert seen == ["1"]                      # the worker has Dask's setting
    finally:
        client.close()
        cluster.close()


GRID = {"k_f": np.linspace(1e4, 2e4, 6), "c_f": [-1.0, 350.0, 700.0], "k_t": [240000.0, 1e12]}


@needs_compiler
@pytest.mark.slow
def test_a_cluster_gives_the_embedded_table_and_each_worker_builds_its_own(cluster):
    client, root = cluster
    embedded = _sweep(GRID, chunk=3)
    remote = _sweep(GRID, chunk=3, client=client)
    assert remote.attrs["where"] == client.scheduler.address
    pd.testing.assert_frame_equal(remote[["status", "message"]], embedded[["status", "message"]])
    np.testing.assert_allclose(remote[list(QUANTITIES)].to_numpy(), embedded[list(QUANTITIES)].to_numpy(),
                               rtol=1e-12, atol=0)
    assert set(remote["status"]) == {"ok", "ParameterError"}        # refused parameters and refused steps
    x0 = np.zeros(18)
    x0[4] = 0.02                                   # an initial state travels with the job to the workers
    lifted = _sweep(GRID, chunk=3, client=client, x0=x0)
    np.testing.assert_allclose(lifted[list(QUANTITIES)].to_numpy(), _sweep(GRID, chunk=3, x0=x0)[list(QUANTITIES)]
                               .to_numpy(), rtol=1e-12, atol=0)
    assert (lifted["status"] == remote["status"]).all()
    ok = (lifted["status"] == "ok").to_numpy()
    assert ok.any() and not np.isclose(lifted["peak_force"].to_numpy()[ok], remote["peak_force"].to_numpy()[ok],
                                       rtol=1e-9).any(), "a run on the workers started at rest"
    for worker in ("0", "1"):                      # sources verified and compiled in each worker's own cache
        cache = root / worker
        assert list(cache.glob("sources/vehicle7dof-*/vehicle7dof/vehicle7dof_model.c"))
        assert list(cache.glob("vehicle7dof-*/COMPLETE"))


@needs_compiler
@pytest.mark.slow
def test_a_worker_killed_mid_sweep_leaves_every_run_exactly_once(cluster, tmp_path):
    client, _ = cluster
    before = set(client.run(os.getpid).values())
    grid = {"k_f": np.linspace(1e4, 2e4, 8), "c_f": np.linspace(300.0, 700.0, 5)}
    plain = _sweep(grid, metrics={"peak": lambda r: float(np.max(np.abs(r["F_a"])))}, chunk=4)
    remote = _sweep(grid, metrics={"peak": _KillOnce(tmp_path, after=12)}, chunk=4, client=client)
    killed = int((tmp_path / "killed").read_text())
    assert killed in before                                      # a worker process really died ...
    assert (tmp_path / "count").stat().st_size > 12              # ... mid-sweep, and the runs went on
    client.wait_for_workers(2, timeout=60)
    assert killed not in set(client.run(os.getpid).values())    # the nanny started a new one
    assert remote.index.tolist() == list(range(40)) and (remote["status"] == "ok").all()
    assert remote["peak"].tolist() == plain["peak"].tolist()


@needs_compiler
@pytest.mark.slow
def test_the_command_runs_on_a_scheduler(cluster, capsys):
    client, _ = cluster
    code, out = _main(capsys, "--vehicle", "6", "--grid", "k_f=10000:20000:4", "--scheduler",
                      client.scheduler.address, "--format", "json")
    assert code == 0, out.err
    data = json.loads(out.out)
    assert data["where"] == client.scheduler.address and data["runs"] == 4 and data["failed"] == 0


@needs_compiler
@pytest.mark.slow
def test_a_cluster_runs_a_compiled_model_of_one_s_own_from_the_sources_that_ran_here(cluster, own_models):
    """The workers compile the sources the client's model was compiled from: a model of one's own has no folder in
    generated/, and one that shares a registered model's name must not run as the registered model."""
    from modelgen.symbolic.factories import model_from_spec

    client, root = cluster
    bump = road_case("bump", t_end=1.0)
    grid = {"c_s": [800.0, 1500.0, 3000.0], "k_s": [1.5e4, 2.5e4]}
    for factory in ("quarter", "impostor"):
        model = model_from_spec(f"{own_models}:{factory}")
        kw = dict(dt=1e-3, params=grid, metrics=["peak:z_s", "rms:travel"], chunk=2, progress=False)
        embedded = sw.sweep(model, bump.road, bump.t_end, **kw)
        remote = sw.sweep(model, bump.road, bump.t_end, client=client, **kw)
        assert (remote["status"] == "ok").all(), remote["message"].tolist()
        assert remote[["peak:z_s", "rms:travel"]].to_numpy().tolist() == \
            embedded[["peak:z_s", "rms:travel"]].to_numpy().tolist()
    assert list(root.glob("*/sources/own_quarter-*/own_quarter/own_quarter_model.c"))


@pytest.mark.slow
def test_a_task_that_fails_for_good_on_a_cluster_is_handed_over_as_its_exception(cluster, monkeypatch):
    """distributed hands a failed future's result over as (type, exception, traceback); the sweep gets the
    exception and makes its runs rows with that error, not a TypeError that loses the table. A worker refuses
    sources whose hash is not the one the task carries."""
    import operator

    client, _ = cluster
    seen = []
    cl.run_chunks(client, operator.getitem, {}, ["a", "b"], lambda chunk, result: seen.append((chunk, result)))
    assert sorted(chunk for chunk, _ in seen) == ["a", "b"]
    assert all(isinstance(result, KeyError) and result.args == (chunk,) for chunk, result in seen), seen

    real = cl.model_ref

    def tampered(model):                      # sources that do not hash to the digest they travel with
        ref = real(model)
        name = f"{model.name}_model.c"
        ref.sources = {**ref.sources, name: ref.sources[name] + b"/* changed */"}
        ref.digest = hashlib.sha256(b"other sources").hexdigest()      # (a digest no worker has built yet)
        ref.key = f"c:{ref.name}:{ref.digest}"
        return ref

    monkeypatch.setattr(cl, "model_ref", tampered)
    frame = _sweep({"k_f": [1e4, 2e4, 3e4]}, metrics=["peak:z"], client=client, chunk=1)
    assert frame["status"].tolist() == ["BuildError"] * 3 and frame["peak:z"].isna().all()
    assert all(m.startswith("the chunk's task failed: ") and "do not match their hash" in m for m in frame["message"])


def test_the_tables_check_accepts_exactly_what_the_parameter_check_accepts():
    """accepted() (the whole table at once) against parameters._checked_value, value by value, every rule."""
    from modelgen.parameters import MAX_MAGNITUDE, MIN_POSITIVE, ParameterSpec, _checked_value, accepted
    edges = [0.0, -0.0, 1.0, -1.0, MIN_POSITIVE, np.nextafter(MIN_POSITIVE, 0), 5e-324, MAX_MAGNITUDE,
             np.nextafter(MAX_MAGNITUDE, np.inf), -MAX_MAGNITUDE, np.nextafter(-MAX_MAGNITUDE, -np.inf), np.inf,
             -np.inf, np.nan, 1e-300, 3.5e11, -2e-13]
    values = np.array(edges + list(np.random.default_rng(0).standard_normal(200) * 10.0 ** np.arange(-15, 15, 0.15)))
    for rule in ("positive", "nonnegative", "finite"):
        spec = ParameterSpec("x", 1.0, "-", rule, "test")
        expected = []
        for v in values:
            try:
                _checked_value(spec, v, "")
                expected.append(True)
            except ParameterError:
                expected.append(False)
        assert accepted(spec, values).tolist() == expected, rule


@needs_compiler
def test_sets_beyond_a_parameters_bounds_are_refused_rows_with_the_single_runs_message():
    """Positive but above 1e12 or below 1e-12: refused with the table's check, the message a run would get."""
    from modelgen.simulation import simulate
    frame = _sweep({"k_f": [14000.0, 2e12, 1e-13]}, metrics={"peak": lambda r: float(np.max(np.abs(r["F_a"])))})
    assert frame["status"].tolist() == ["ok", "ParameterError", "ParameterError"]
    for k_f, message in zip(frame["k_f"][1:], frame["message"][1:]):
        with pytest.raises(ParameterError) as single:
            simulate("vehicle7dof", CASE.road, CASE.t_end, dt=DT, params={"k_f": float(k_f)})
        assert message == str(single.value)
