"""The command line: matrices as text and JSON, usage errors."""

import json
import subprocess
import sys

import numpy as np

from modelgen.symbolic.vehicle7dof import vehicle7dof


def run(*args):
    return subprocess.run([sys.executable, "-m", "modelgen", *args], capture_output=True, text=True)


def test_matrices_json_has_every_matrix_and_label_list(tmp_path):
    params = tmp_path / "p.toml"
    params.write_text("k_f = 20000\n")
    proc = run("matrices", "--params", str(params), "--format", "json")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    keys = {"A_tilde", "B1_tilde", "B2_tilde", "D", "A", "B1", "B2", "C",
            "tracking_states", "regulator_states", "inputs", "road_inputs", "measurements"}
    assert set(data) == keys
    v = vehicle7dof()
    p = v.catalogue.defaults().replace(k_f=20000.0)
    for name, m in v.matrices().items():
        assert np.allclose(np.array(data[name]), m.numeric(p)), name
    assert np.array(data["A_tilde"]).shape == (18, 18) and np.array(data["C"]).shape == (8, 14)
    assert data["regulator_states"][2:5] == ["phi'", "theta'", "z'"]
    assert len(data["measurements"]) == 8


def test_matrices_text_is_labelled():
    proc = run("matrices")
    assert proc.returncode == 0
    assert "A_tilde (18x18)" in proc.stdout and "C (8x14)" in proc.stdout
    assert "z_rr" in proc.stdout


def test_usage_errors_exit_2_without_traceback():
    for args in (["nonsense"], ["matrices", "--format", "xml"], []):
        proc = run(*args)
        assert proc.returncode == 2, args
        assert "Traceback" not in proc.stderr


# Output that is not finite, and the exit statuses -------------------------------------------------

import pytest

from modelgen.cli import main
from modelgen.commands._common import emit_json, require_finite
from modelgen.errors import ModelgenError, ParameterError
from modelgen.parameters import APPENDIX_A


def test_emit_json_refuses_nan_and_infinity_and_writes_nothing(capsys):
    with pytest.raises(ModelgenError, match=r"not finite: A\[1\]\[0\] = inf; nothing was written"):
        emit_json({"A": [[1.0, 2.0], [float("inf"), 0.0]], "b": 1})
    with pytest.raises(ModelgenError, match=r"records\[0\]\.ours = nan"):
        emit_json({"records": [{"ours": float("nan")}]})
    assert capsys.readouterr().out == ""
    emit_json({"A": [[1.0]], "none": None})
    assert json.loads(capsys.readouterr().out) == {"A": [[1.0]], "none": None}


def test_require_finite_names_the_parameters_that_drive_the_result_non_finite():
    def evaluate(params):
        # stands for a result that overflows when k_f alone is large
        return {"A": np.array([[params["k_f"] * 1e300, params["c_f"]]])}

    params = APPENDIX_A.defaults().replace(k_f=1e12, c_f=5.0, q_1=3.0)
    with pytest.raises(ParameterError) as info:
        require_finite("matrices", evaluate(params), params, evaluate)
    msg = str(info.value)
    assert "A[0][0] = inf" in msg and "k_f = 1e+12" in msg and "c_f" not in msg and "q_1" not in msg
    # without an evaluator every changed value is named
    with pytest.raises(ParameterError, match="with c_f = 5, k_f = 1e\\+12, q_1 = 3 \\(changed from Appendix A\\)"):
        require_finite("matrices", evaluate(params), params)
    require_finite("matrices", evaluate(APPENDIX_A.defaults()), APPENDIX_A.defaults())
    with pytest.raises(ModelgenError, match="with the default parameters"):
        require_finite("gains", {"K": [float("nan")]}, APPENDIX_A.defaults())


def test_gains_refuses_a_comparison_that_divides_by_zero(tmp_path, capsys):
    # A control weight so large that the gain rounds to zero: the inverse-optimality finding is undefined.
    f = tmp_path / "q6.toml"
    f.write_text("q_6 = 1e12\n")
    assert main(["gains", "--params", str(f), "--format", "json"]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert "modelgen gains: error: the comparison of the gains with Appendix B is not defined with q_6 = 1e+12" in out.err
    assert out.err.count("\n") == 1


def test_empty_params_argument_is_refused(capsys):
    assert main(["matrices", "--params", ""]) == 2
    assert "parameter files must end in .toml or .json" in capsys.readouterr().err


def test_interrupt_and_closed_pipe_end_without_traceback(monkeypatch, capsys):
    from modelgen.commands import matrices

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(matrices, "run", interrupted)
    assert main(["matrices"]) == 130
    assert capsys.readouterr().err == "modelgen matrices: interrupted\n"
    proc = subprocess.run(f"{sys.executable} -m modelgen matrices | head -c 10", shell=True, capture_output=True,
                          text=True, timeout=120)
    assert proc.stdout == "A_tilde (1" and proc.stderr == ""


@pytest.mark.parametrize("seed", ["-1", str(2 ** 63), "x"])
def test_crosscheck_seed_out_of_range_is_a_usage_error(seed, capsys):
    with pytest.raises(SystemExit) as info:
        main(["crosscheck", "--seed", seed])
    assert info.value.code == 2
    assert "argument --seed: must be an integer from 0 to 2**63 - 1" in capsys.readouterr().err
