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
