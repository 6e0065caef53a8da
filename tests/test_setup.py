"""The README's quick start and .ci/run agree, and the examples run."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from _codegen_support import needs_compiler

ROOT = Path(__file__).resolve().parents[1]


def quick_start():
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Quick start.*?```\n(.*?)```", text, re.S)
    assert block, "README.md has no quick-start code block"
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_quick_start_is_two_commands_and_ci_runs_the_second():
    commands = quick_start()
    assert len(commands) == 2
    install_and_run, test = commands
    assert install_and_run.startswith("python -m pip install -e .") and "python -m modelgen" in install_and_run
    assert "[test]" in test and "pytest" in test
    ci = (ROOT / ".ci" / "run").read_text()
    assert f'TEST_CMD="{test}"' in ci
    assert 'eval "$TEST_CMD"' in ci


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "examples").glob("*.py")))
def test_example_runs(script):
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / script)], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)
    assert proc.returncode == 0, proc.stderr


# The package as a library ----------------------------------------------------

def test_import_modelgen_is_light_and_exports_what_a_user_types():
    code = ("import sys, modelgen\n"
            "heavy = [m for m in ('sympy', 'jinja2', 'matplotlib') if m in sys.modules]\n"
            "assert not heavy, heavy\n"
            "assert set(modelgen.__all__) <= set(dir(modelgen))\n"
            "import types\n"
            "assert isinstance(modelgen.simulate, types.FunctionType), modelgen.simulate\n"
            "import modelgen.simulation as sim\n"
            "assert modelgen.simulate is sim.simulate and modelgen.load is sim.load\n"
            "for name in modelgen.__all__:\n"
            "    getattr(modelgen, name)\n"
            "print('ok')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0 and proc.stdout == "ok\n", proc.stderr
    import modelgen
    assert {"Model", "TIME", "Catalogue", "ParameterSpec", "ParameterSet", "load", "simulate", "simulate_batch", "summary", "sweep",
            "SlantedBump", "Step", "SampledRoad", "SampledInput", "FunctionInput", "vehicle7dof", "quarter_car",
            "ModelgenError", "ParameterError", "build", "crosscheck", "lqr", "kalman_bucy", "LinearController", "ControllerDesign", "optimise",
            "export_fmu",
            "ShapeError", "BuildError", "SimulationError"} == set(modelgen.__all__)
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        modelgen.no_such_name


def test_cache_location(monkeypatch, tmp_path):
    from modelgen.codegen import paths
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "c"))
    assert paths.cache_root()[0] == tmp_path / "c"
    monkeypatch.delenv("MODELGEN_CACHE")
    assert paths.cache_root()[0] == ROOT / ".cache" / "modelgen"       # a source checkout keeps its own
    # an installed package: the user cache, never the package folder
    monkeypatch.setattr(paths, "SOURCE_TREE", None)
    monkeypatch.setattr(paths, "PACKAGE", tmp_path / "site-packages" / "modelgen")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert paths.cache_root()[0] == tmp_path / "xdg" / "modelgen"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert paths.cache_root()[0] == tmp_path / "home" / ".cache" / "modelgen"
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "site-packages" / "modelgen" / "cache"))
    from modelgen.errors import BuildError
    with pytest.raises(BuildError, match="inside the installed package"):
        paths.cache_root()


def test_an_installed_package_never_writes_generated_sources_into_itself(monkeypatch, tmp_path):
    from modelgen.codegen import build, paths
    from modelgen.errors import BuildError
    package = tmp_path / "site-packages" / "modelgen"
    monkeypatch.setattr(paths, "SOURCE_TREE", None)
    monkeypatch.setattr(paths, "PACKAGE", package)
    with pytest.raises(BuildError, match="say where the generated sources go"):
        build.generate(["vehicle7dof"])
    with pytest.raises(BuildError, match="inside the installed modelgen package"):
        build.generate(["vehicle7dof"], package / "_generated")
    assert not package.exists()


def _copy_source_tree(target: Path) -> Path:
    """What a source distribution holds: the files the wheel is built from (no caches, no build output)."""
    target.mkdir()
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(ROOT / name, target / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.so", "*.egg-info")
    for name in ("modelgen", "templates", "generated"):
        shutil.copytree(ROOT / name, target / name, ignore=ignore)
    return target


def _clean_env(**extra) -> dict:
    # Without PYTHONPATH the source tree cannot win; the test then proves which copy ran.
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MODELGEN_CACHE", "PYTHONSTARTUP")}
    env.update(extra)
    return env


def _venv(path: Path) -> Path:
    # System site-packages give numpy, sympy, cffi, pip and a recent setuptools without a network (no
    # bundled pip: its older setuptools would shadow the system's); they also hold the editable install
    # of the main checkout, which is exactly what the checks below must rule out.
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", str(path)],
                   check=True, env=_clean_env(), timeout=300)
    return path / "bin" / "python"


_SMOKE = """
import json, sys
import numpy as np
import modelgen
from modelgen.codegen import paths
r = modelgen.simulate(modelgen.load('vehicle7dof'), modelgen.SlantedBump(height=0.05), 1.0, dt=0.001)
print(json.dumps({"file": modelgen.__file__, "templates": str(paths.TEMPLATES), "generated": str(paths.GENERATED),
                  "installed": paths.installed(), "t_end": float(r.t[-1]),
                  "z_max": float(np.max(np.abs(r["z"])))}))
"""


@pytest.mark.slow
@needs_compiler
def test_wheel_installs_and_runs_from_another_folder(tmp_path):
    src = _copy_source_tree(tmp_path / "src")
    env = _clean_env()
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation",
                    "-w", str(tmp_path / "wheels")], check=True, capture_output=True, env=env, timeout=600)
    wheel, = (tmp_path / "wheels").glob("modelgen-*.whl")
    python = _venv(tmp_path / "venv")
    subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", "--ignore-installed",
                    str(wheel)], check=True, capture_output=True, env=env, timeout=600)
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True, env=env).stdout.strip())
    package = site / "modelgen"
    before = sorted(p.relative_to(package) for p in package.rglob("*") if "__pycache__" not in p.parts)
    elsewhere, cache = tmp_path / "elsewhere", tmp_path / "cache"
    elsewhere.mkdir()
    proc = subprocess.run([str(python), "-c", _SMOKE], capture_output=True, text=True, cwd=elsewhere,
                          env=_clean_env(MODELGEN_CACHE=str(cache)), timeout=600)
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout.splitlines()[-1])
    # the wheel's copy ran: the package, its templates and generated sources are all in the venv
    assert Path(got["file"]) == package / "__init__.py"
    assert got["installed"] and Path(got["templates"]) == package / "_templates"
    assert Path(got["generated"]) == package / "_generated"
    # and the data files of the subpackages: the report's templates, the thesis's measured ledgers
    assert (package / "report" / "templates" / "report.html.j2").is_file()
    # the FMU templates, in their own folder (setup.py's package_data lists it)
    assert sorted(p.name for p in (package / "_templates" / "fmu").glob("*.j2")) == \
        sorted(p.name for p in (ROOT / "templates" / "fmu").glob("*.j2")) != []
    assert sorted(p.name for p in (package / "thesis" / "ledgers").glob("*.json")) == \
        sorted(p.name for p in (ROOT / "modelgen" / "thesis" / "ledgers").glob("*.json"))
    assert (package / "_generated" / "vehicle7dof" / "vehicle7dof_model.c").read_bytes() == \
        (ROOT / "generated" / "vehicle7dof" / "vehicle7dof_model.c").read_bytes()
    # the build went to MODELGEN_CACHE and nothing was written into the installed package
    assert [p for p in cache.iterdir() if p.name.startswith("vehicle7dof-")]
    after = sorted(p.relative_to(package) for p in package.rglob("*") if "__pycache__" not in p.parts)
    assert after == before
    assert list(elsewhere.iterdir()) == []
    # the same numbers as the source tree (same C, same compiler and flags: bit for bit)
    import numpy as np
    import modelgen
    r = modelgen.simulate(modelgen.load("vehicle7dof", verbose=False), modelgen.SlantedBump(height=0.05), 1.0,
                          dt=0.001)
    assert got["t_end"] == 1.0 and got["z_max"] == float(np.max(np.abs(r["z"]))) > 0.0
    # the command line of the installed package: checks its own generated/, refuses to write into itself
    check = subprocess.run([str(tmp_path / "venv" / "bin" / "modelgen"), "build", "--check", "--model",
                            "vehicle7dof"], capture_output=True, text=True, cwd=elsewhere,
                           env=_clean_env(MODELGEN_CACHE=str(cache)), timeout=600)
    assert check.returncode == 0 and "up to date" in check.stdout, check.stderr
    write = subprocess.run([str(python), "-m", "modelgen", "build", "--no-compile", "--model", "vehicle7dof"],
                           capture_output=True, text=True, cwd=elsewhere, env=_clean_env(MODELGEN_CACHE=str(cache)),
                           timeout=600)
    assert write.returncode == 2 and "say where the generated sources go" in write.stderr
    assert "Traceback" not in write.stderr


@pytest.mark.slow
def test_editable_install_reads_the_repository_folders(tmp_path):
    src = _copy_source_tree(tmp_path / "src")
    python = _venv(tmp_path / "venv")
    subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "--no-index", "--no-build-isolation",
                    "--ignore-installed", "-e", str(src)], check=True, capture_output=True, env=_clean_env(),
                   timeout=600)
    code = ("import json, modelgen\nfrom modelgen.codegen import paths\n"
            "print(json.dumps([modelgen.__file__, str(paths.TEMPLATES), str(paths.cache_root()[0])]))")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = subprocess.run([str(python), "-c", code], capture_output=True, text=True, cwd=elsewhere,
                          env=_clean_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr
    file, templates, cache = json.loads(proc.stdout)
    assert Path(file) == src / "modelgen" / "__init__.py"
    assert Path(templates) == src / "templates" and Path(cache) == src / ".cache" / "modelgen"
