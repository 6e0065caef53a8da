"""The scalar loop wastes nothing: each angle's sine and cosine in one call, every road time evaluated once."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from modelgen.codegen.build import CFLAGS, find_compiler
from modelgen.codegen.render import function_body

GENERATED = Path(__file__).resolve().parents[1] / "generated"
TEMPLATE = Path(__file__).resolve().parents[1] / "templates" / "simulate.c.j2"


def _called(tmp_path, model) -> list:
    """The functions the compiled ``<model>_model.c`` calls, read from the relocations of its object file."""
    cc = find_compiler()
    if "gcc" not in Path(cc[0]).name and "cc" != Path(cc[0]).name or shutil.which("objdump") is None:
        pytest.skip("needs gcc and objdump")
    obj = tmp_path / "m.o"
    subprocess.run(cc + list(CFLAGS) + ["-c", f"-I{GENERATED / model}", str(GENERATED / model / f"{model}_model.c"),
                                        "-o", str(obj)], check=True, capture_output=True)
    dump = subprocess.run(["objdump", "-dr", str(obj)], check=True, capture_output=True, text=True).stdout
    return re.findall(r"R_X86_64_PLT32\s+(\w+)", dump)


@pytest.mark.parametrize("model", ["vehicle7dof", "vehicle7dof_onoff", "vehicle7dof_hydraulic"])
def test_each_angle_has_one_sincos_call(tmp_path, model):
    """Roll and pitch: their sine and cosine come from one mg_sincos per function (rhs, jacobian, outputs, and
    rhs_outputs), never apart; libm is called only by its fallback beyond 2^19 pi/2, where gcc makes the pair one
    sincos."""
    source = (GENERATED / model / f"{model}_model.c").read_text()
    functions = ("rhs", "jacobian", "outputs", "rhs_outputs")
    for function in functions:
        body = function_body(source, f"{model}_{function}")
        assert body.count("mg_sincos(x[2], ") == 1 and body.count("mg_sincos(x[3], ") == 1, function
        assert "mg_sin(" not in body and "mg_cos(" not in body, function
    calls = _called(tmp_path, model)
    if not calls:
        pytest.skip("no PLT relocations to read on this platform")
    assert calls.count("sincos") == 2 * len(functions)
    assert "sin" not in calls and "cos" not in calls


def test_a_road_time_is_evaluated_once_per_step():
    """RK4's two middle stages share one road evaluation, the last stage's road is the next step's first."""
    text = TEMPLATE.read_text()
    rk4 = text[text.index("static void rk4_step"):text.index("static void km_step")]
    assert rk4.count("road_at(") == 2 and rk4.count("stage(") == 4
    km = text[text.index("static void km_step"):text.index("static int is_road_state")]
    assert km.count("road_at(") == 3 and km.count("stage(") == 5
