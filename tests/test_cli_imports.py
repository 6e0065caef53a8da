"""The command line imports what a command needs when it runs: usage errors, ``--help`` and a no-op build stay light."""

import json
import subprocess
import sys

import pytest

from modelgen.cli import _command_names

#: What no command needs in order to parse its arguments or print its help.
HEAVY = ("sympy", "scipy.optimize", "scipy.linalg", "matplotlib", "jinja2", "pandas", "dask")

#: Runs ``python -m modelgen ARGS`` (as __main__.py does) and writes, after the command's own output, one last
#: line on stderr: the heavy modules it left imported, as JSON.
_PROBE = """
import json, runpy, sys
heavy = json.loads(sys.argv[1])
sys.argv = ["modelgen"] + sys.argv[2:]
try:
    runpy.run_module("modelgen", run_name="__main__", alter_sys=True)
except SystemExit as exc:
    status = exc.code
sys.stdout.flush()
print(json.dumps({"status": status, "heavy": sorted(m for m in heavy if m in sys.modules)}), file=sys.stderr)
"""


def _run(*args):
    """``(status, stdout, stderr, heavy modules imported)`` of ``python -m modelgen *args`` in a fresh interpreter."""
    proc = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(HEAVY), *args], capture_output=True, text=True,
                          timeout=300)
    *err, last = proc.stderr.splitlines(keepends=True)
    probe = json.loads(last)
    assert proc.returncode == 0, proc.stderr
    return probe["status"], proc.stdout, "".join(err), probe["heavy"]


@pytest.mark.parametrize("args, message", [
    (["build", "--format", "nope"], "python -m modelgen build: error: argument --format: invalid choice: 'nope' "
                                    "(choose from 'text', 'json')"),
    (["sweep", "--bogus"], "python -m modelgen sweep: error: the following arguments are required: tau|omega|params"),
    (["sweep", "tau", "--points", "1"], "python -m modelgen sweep tau: error: argument --points: must be an integer "
                                        "of at least 2 (got '1')"),
    (["tables", "--gains", "nope"], "python -m modelgen tables: error: argument --gains: invalid choice: 'nope' "
                                    "(choose from 'computed', 'thesis')"),
    (["optimise", "--method", "nope"], "python -m modelgen optimise: error: argument --method: invalid choice: "
                                       "'nope' (choose from 'SLSQP', 'L-BFGS-B')"),
    (["fmu", "--kind", "nope"], "python -m modelgen fmu: error: argument --kind: invalid choice: 'nope' "
                                "(choose from 'me', 'cs', 'both')"),
    (["crosscheck", "--seed", "-1"], "python -m modelgen crosscheck: error: argument --seed: must be an integer "
                                     "from 0 to 2**63 - 1 (got '-1')"),
    (["gains", "--bogus"], "python -m modelgen gains: error: unrecognized arguments: --bogus"),
    (["matrices", "--bogus"], "python -m modelgen matrices: error: unrecognized arguments: --bogus"),
    (["reproduce", "--gains", "nope"], "python -m modelgen reproduce: error: argument --gains: invalid choice: "
                                       "'nope' (choose from 'computed', 'thesis')"),
])
def test_a_usage_error_is_one_line_and_imports_nothing_heavy(args, message):
    status, out, err, heavy = _run(*args)
    assert (status, out, err) == (2, "", message + "\n")
    assert heavy == []


@pytest.mark.parametrize("args", [[name, "--help"] for name in _command_names()]
                         + [["--help"], ["sweep", "params", "--help"]])
def test_help_imports_nothing_heavy(args):
    status, out, err, heavy = _run(*args)
    command = " ".join(a for a in args if a != "--help")
    assert status == 0 and err == ""
    assert out.startswith(f"usage: python -m modelgen {command}".rstrip())
    assert heavy == []


def test_the_top_level_help_lists_every_command():
    status, out, err, heavy = _run("--help")
    listed = {line.split()[0] for line in out.splitlines() if line.startswith("    ") and not line.startswith("     ")}
    assert status == 0 and listed == set(_command_names())


def test_a_build_with_nothing_to_do_imports_no_sympy(tmp_path):
    out = tmp_path / "generated"
    status, text, err, heavy = _run("build", "--model", "vehicle7dof", "--output", str(out))
    assert status == 0 and err == "" and f"wrote {out}" in text            # the first build renders (sympy, jinja2)
    status, text, err, heavy = _run("build", "--model", "vehicle7dof", "--output", str(out))
    assert status == 0 and err == ""
    assert "wrote" not in text and "vehicle7dof: up to date" in text
    assert heavy == []


def test_the_methods_optimise_offers_are_the_optimisers():
    from modelgen.commands.optimise import METHODS
    from modelgen.simulation.optimise import OPTIMISERS

    assert METHODS == OPTIMISERS


def test_the_fmu_package_still_reaches_its_submodules_and_exporter():
    """``modelgen.fmu`` loads its exporter on first use; its submodules and names are reached as before."""
    code = ("import modelgen.fmu as f, sys; assert 'modelgen.fmu.export' not in sys.modules; "
            "assert f.export.KINDS is f.KINDS and f.variables.__name__ == 'modelgen.fmu.variables'; "
            "assert f.export_fmu is f.export.export_fmu and f.FMUExport is f.export.FMUExport; "
            "import modelgen; assert modelgen.export_fmu is f.export_fmu; print('ok')")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        import modelgen.fmu
        modelgen.fmu.nothing
