"""The build: --check, the content-hash cache, concurrent builds, compiler failures and no compiler."""

from __future__ import annotations

import shutil
import subprocess
import sys

import numpy as np
import pytest

from _codegen_support import copy_templates, needs_compiler, toy_model
from modelgen.codegen import build
from modelgen.codegen.paths import SOURCE_TREE
from modelgen.errors import BuildError


def test_check_reports_a_diff_when_generated_is_stale(tmp_path):
    stale = tmp_path / "generated"
    shutil.copytree(build.GENERATED / "vehicle7dof", stale / "vehicle7dof")
    source = stale / "vehicle7dof" / "vehicle7dof_model.c"
    source.write_text(source.read_text().replace("dx[2] = x[0];", "dx[2] = 2*x[0];"))
    diff = build.check(["vehicle7dof"], stale)
    assert "-    dx[2] = 2*x[0];" in diff and "+    dx[2] = x[0];" in diff
    (stale / "vehicle7dof" / "vehicle7dof.json").unlink()
    assert "/dev/null" in build.check(["vehicle7dof"], stale)


def test_check_command_fails_with_exit_2_and_a_diff(tmp_path):
    stale = tmp_path / "generated"
    shutil.copytree(build.GENERATED / "vehicle7dof", stale / "vehicle7dof")
    (stale / "vehicle7dof" / "vehicle7dof.h").write_text("/* stale */\n")
    proc = subprocess.run([sys.executable, "-m", "modelgen", "build", "--check", "--model", "vehicle7dof",
                           "--output", str(stale)], capture_output=True, text=True, cwd=SOURCE_TREE)
    assert proc.returncode == 2
    assert "-/* stale */" in proc.stdout
    assert "out of date" in proc.stderr


def test_generate_writes_only_changed_files(tmp_path):
    model = toy_model()
    first = build.generate([model], tmp_path)
    assert all(first.values())
    assert not any(build.generate([model], tmp_path).values())


@needs_compiler
def test_cache_rebuilds_on_template_or_model_change_only(tmp_path):
    cache = tmp_path / "cache"
    build.generate([toy_model()], tmp_path / "a")
    folder, name, compiled = build.compile_model("toy", tmp_path / "a", cache)
    assert compiled
    assert build.compile_model("toy", tmp_path / "a", cache) == (folder, name, False)
    # a template change
    templates = copy_templates(tmp_path)
    (templates / "model.c.j2").write_text((templates / "model.c.j2").read_text() + "/* changed */\n")
    build.generate([toy_model()], tmp_path / "b", templates)
    folder_b, _, compiled_b = build.compile_model("toy", tmp_path / "b", cache)
    assert compiled_b and folder_b != folder
    # a model change (a different default parameter value)
    build.generate([toy_model(scale=2.0)], tmp_path / "c")
    folder_c, _, compiled_c = build.compile_model("toy", tmp_path / "c", cache)
    assert compiled_c and folder_c not in (folder, folder_b)
    # a flag change
    _, _, compiled_d = build.compile_model("toy", tmp_path / "a", cache, cflags=build.CFLAGS + ("-DMODELGEN_X",))
    assert compiled_d
    assert not [p for p in cache.iterdir() if p.name.startswith(".build-")]


@needs_compiler
def test_compiler_failure_carries_the_compiler_output(tmp_path):
    build.generate([toy_model()], tmp_path)
    source = tmp_path / "toy" / "toy_model.c"
    source.write_text(source.read_text().replace("dx[0] = x[1];", "dx[0] = x[1] +* ;"))
    with pytest.raises(BuildError) as err:
        build.compile_model("toy", tmp_path, tmp_path / "cache")
    assert "toy_model.c" in str(err.value) and "error" in str(err.value)
    assert not [p for p in (tmp_path / "cache").iterdir() if p.name.startswith(".build-")]


def test_no_compiler_says_how_to_install_one_and_numpy_still_works(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-cc")
    monkeypatch.setattr(build.sysconfig, "get_config_var", lambda key: None)
    with pytest.raises(BuildError, match="apt-get install gcc"):
        build.find_compiler()
    from modelgen.simulation.roads import SlantedBump
    from modelgen.simulation.simulate import simulate
    res = simulate("vehicle7dof", SlantedBump(height=0.05), 0.05, dt=0.002, backend="numpy")
    assert res.stats.backend == "numpy" and np.all(np.isfinite(res["z"]))


@needs_compiler
def test_two_concurrent_builds_both_succeed_and_leave_one_module(tmp_path):
    out, cache = tmp_path / "gen", tmp_path / "cache"
    cmd = [sys.executable, "-m", "modelgen", "build", "--model", "vehicle7dof", "--output", str(out),
           "--cache-dir", str(cache)]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=SOURCE_TREE)
             for _ in range(2)]
    results = [p.communicate(timeout=300) + (p.returncode,) for p in procs]
    for stdout, stderr, code in results:
        assert code == 0, stderr
    built = [p for p in cache.iterdir() if p.name.startswith("vehicle7dof-")]
    assert len(built) == 1 and (built[0] / "COMPLETE").exists()
    assert not [p for p in cache.iterdir() if p.name.startswith(".build-")]
    assert build.check(["vehicle7dof"], out) == ""
    from modelgen.simulation.backends import CompiledModel
    model = CompiledModel(build.load_extension("vehicle7dof", out, cache, verbose=False))
    assert model.rhs(0.0, np.zeros(18)).tolist() == [0.0] * 18
