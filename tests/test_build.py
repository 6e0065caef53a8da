"""The build: --check, the verified content-hash cache under faults, concurrent builds, $CC, compiler failures and no compiler."""

from __future__ import annotations

import functools
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from _codegen_support import HAVE_COMPILER, copy_templates, needs_compiler, toy_model
from modelgen.codegen import build
from modelgen.codegen import cache as cachemod
from modelgen.codegen import rendercache
from modelgen.codegen.paths import PACKAGE
from modelgen.codegen.render import render
from modelgen.codegen.paths import SOURCE_TREE
from modelgen.errors import BuildError

#: The toy model's builds in this file test the cache, the locks and the compiler handling, not the
#: generated code's speed: they compile unoptimised (build.CFLAGS with -O0 for -O3, every other flag kept),
#: which takes a third of the time. The default flags are compiled and checked against lambdify by
#: test_codegen and run by every simulation test.
TOY_CFLAGS = tuple("-O0" if flag == "-O3" else flag for flag in build.CFLAGS)
assert TOY_CFLAGS != build.CFLAGS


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
    folder, name, compiled = build.compile_model("toy", tmp_path / "a", cache, cflags=TOY_CFLAGS)
    assert compiled
    assert build.compile_model("toy", tmp_path / "a", cache, cflags=TOY_CFLAGS) == (folder, name, False)
    # a template change
    templates = copy_templates(tmp_path)
    (templates / "model.c.j2").write_text((templates / "model.c.j2").read_text() + "/* changed */\n")
    build.generate([toy_model()], tmp_path / "b", templates)
    folder_b, _, compiled_b = build.compile_model("toy", tmp_path / "b", cache, cflags=TOY_CFLAGS)
    assert compiled_b and folder_b != folder
    # a model change (a different default parameter value)
    build.generate([toy_model(scale=2.0)], tmp_path / "c")
    folder_c, _, compiled_c = build.compile_model("toy", tmp_path / "c", cache, cflags=TOY_CFLAGS)
    assert compiled_c and folder_c not in (folder, folder_b)
    # a flag change
    _, _, compiled_d = build.compile_model("toy", tmp_path / "a", cache, cflags=TOY_CFLAGS + ("-DMODELGEN_X",))
    assert compiled_d
    assert not [p for p in cache.iterdir() if p.name.startswith(".build-")]


@needs_compiler
def test_compiler_failure_carries_the_compiler_output(tmp_path):
    build.generate([toy_model()], tmp_path)
    source = tmp_path / "toy" / "toy_model.c"
    source.write_text(source.read_text().replace("dx[0] = x[1];", "dx[0] = x[1] +* ;"))
    with pytest.raises(BuildError) as err:
        build.compile_model("toy", tmp_path, tmp_path / "cache", cflags=TOY_CFLAGS)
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


# build --check: what a diff cannot show ----------------------------------------

def test_check_catches_crlf_stray_empty_files_and_bytes_that_are_not_utf8(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(build.GENERATED / "vehicle7dof", gen / "vehicle7dof")
    folder = gen / "vehicle7dof"
    header = folder / "vehicle7dof.h"
    header.write_bytes(header.read_bytes().replace(b"\n", b"\r\n"))
    (folder / "notes.txt").write_bytes(b"")
    model_c = folder / "vehicle7dof_model.c"
    data = model_c.read_bytes()
    model_c.write_bytes(data[:100] + b"\xff\xfe" + data[100:])
    report = build.check(["vehicle7dof"], gen, cached=True)
    assert "generated/vehicle7dof/vehicle7dof.h: CRLF line endings" in report
    assert "generated/vehicle7dof/notes.txt: stray empty file" in report
    assert "generated/vehicle7dof/vehicle7dof_model.c: not UTF-8 (byte 0xff at offset 100)" in report
    # the command: a clean error, no traceback
    proc = subprocess.run([sys.executable, "-m", "modelgen", "build", "--check", "--model", "vehicle7dof",
                           "--output", str(gen)], capture_output=True, text=True, cwd=SOURCE_TREE)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "CRLF line endings" in proc.stdout and "not UTF-8" in proc.stdout and "out of date" in proc.stderr
    # rebuilding rewrites the damaged files with mode 0644; the stray file is the user's to remove
    model_c.chmod(0o600)
    written = build.generate(["vehicle7dof"], gen)
    assert written[header] and written[model_c] and not written[folder / "vehicle7dof.json"]
    assert all((p.stat().st_mode & 0o777) == 0o644 for p in written)
    assert build.check(["vehicle7dof"], gen, cached=True).splitlines() == [
        "generated/vehicle7dof/notes.txt: stray empty file, not generated by modelgen; remove it"]


def test_check_reports_stray_entries_beside_the_models(tmp_path):
    gen = tmp_path / "generated"
    shutil.copytree(build.GENERATED, gen)
    (gen / "old_model").mkdir()
    (gen / "README").write_text("")
    report = build.check(None, gen, cached=True)
    assert report.splitlines() == [
        "generated/README: stray file, not a registered model; remove it",
        "generated/old_model: stray folder, not a registered model; remove it"]


# The verified cache: fault injection -------------------------------------------
# Every load that could crash (a damaged or planted library) runs in a subprocess, and the test asserts a
# clean exit and a correct result: a signal death would show as a negative return code.

_LOAD_TOY = r"""
import json, sys, warnings
from modelgen.codegen import build
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    ext = build.load_extension("toy", sys.argv[1], sys.argv[2], cflags=tuple(json.loads(sys.argv[3])), verbose=False)
ffi, lib = ext.ffi, ext.lib
dx = ffi.new("double[3]")
lib.toy_rhs(0.5, ffi.new("double[3]", [0.3, -0.2, 0.1]), ffi.new("double[1]", [0.5]), ffi.new("double[1]", [0.25]),
            ffi.new("double[3]", [4.0, 0.3, 1.5]), dx)
print(json.dumps({"dx": list(dx), "compiled": ext.compiled, "warnings": [str(w.message) for w in caught]}))
"""


@functools.cache
def _toy_reference():
    """The toy's right-hand side at the _LOAD_TOY point by lambdify (built once: every load compares with it)."""
    import sympy as sp
    from modelgen.symbolic.model import TIME
    m = toy_model()
    f = sp.lambdify([TIME, *m.states, *m.inputs, *m.road_inputs, *m.parameters], list(m.rhs), modules="math")
    return np.array(f(0.5, 0.3, -0.2, 0.1, 0.5, 0.25, 4.0, 0.3, 1.5))


_TOY_FLAGS = json.dumps(TOY_CFLAGS)


def _load_toy(gen, cache, env=None, **kw):
    """Load the toy model in a fresh interpreter; returns the process and what it printed (``None`` on failure)."""
    proc = subprocess.run([sys.executable, "-c", _LOAD_TOY, str(gen), str(cache), _TOY_FLAGS], capture_output=True,
                          text=True, cwd=SOURCE_TREE, env=env, timeout=300, **kw)
    got = json.loads(proc.stdout.splitlines()[-1]) if proc.returncode == 0 else None
    if got is not None:
        np.testing.assert_allclose(got["dx"], _toy_reference(), rtol=1e-13, atol=1e-13)
    return proc, got


@pytest.fixture(scope="module")
def toy_cache(tmp_path_factory):
    """A generated toy model and a cache holding its verified build."""
    folder = tmp_path_factory.mktemp("toycache")
    build.generate([toy_model()], folder / "gen")
    proc, got = _load_toy(folder / "gen", folder / "cache")
    assert got is not None and got["compiled"], proc.stderr
    return folder / "gen", folder / "cache"


def _fresh_copy(toy_cache, tmp_path):
    gen, cache = toy_cache
    shutil.copytree(cache, tmp_path / "cache")
    entry, = [p for p in (tmp_path / "cache").iterdir() if p.name.startswith("toy-") and p.is_dir()]
    library, = entry.glob("_modelgen_toy_*.so")
    return gen, tmp_path / "cache", entry, library


def _entries(cache):
    return sorted(p.name for p in cache.iterdir() if not p.name.startswith((".lock-", "render-")))


@needs_compiler
def test_a_valid_entry_is_loaded_without_a_rebuild(toy_cache, tmp_path):
    gen, cache, entry, library = _fresh_copy(toy_cache, tmp_path)
    proc, got = _load_toy(gen, cache)
    assert proc.returncode == 0, proc.stderr
    assert got["compiled"] is False and got["warnings"] == []


@needs_compiler
@pytest.mark.parametrize("damage", ["truncate", "flip", "empty", "delete"])
def test_a_damaged_library_is_detected_and_rebuilt_not_loaded(toy_cache, tmp_path, damage):
    gen, cache, entry, library = _fresh_copy(toy_cache, tmp_path)
    good = library.read_bytes()
    if damage == "truncate":
        library.write_bytes(good[:len(good) // 2])
    elif damage == "flip":
        middle = len(good) // 2
        library.write_bytes(good[:middle] + bytes(b ^ 0xFF for b in good[middle:middle + 64]) + good[middle + 64:])
    elif damage == "empty":
        library.write_bytes(b"")
    else:
        library.unlink()
    proc, got = _load_toy(gen, cache)
    assert proc.returncode == 0, proc.stderr             # not SIGBUS, not SIGILL, not SIGSEGV
    assert got["compiled"] is True
    warning, = got["warnings"]
    assert "is not usable" in warning and "rebuilding it" in warning and library.name in warning
    cachemod.verify(entry, [library.name])                 # a complete entry again, and no debris
    assert _entries(cache) == [entry.name]


def _planted_library(tmp_path) -> Path:
    source = tmp_path / "planted.c"
    source.write_text('#include <stdio.h>\n#include <stdlib.h>\n'
                      '__attribute__((constructor)) static void planted(void) {\n'
                      '    FILE *f = fopen(getenv("MODELGEN_PLANTED"), "w");\n'
                      '    if (f) { fputs("planted code ran\\n", f); fclose(f); }\n}\n')
    out = tmp_path / "planted.so"
    subprocess.run(build.find_compiler() + ["-shared", "-fPIC", str(source), "-o", str(out)], check=True)
    return out


@needs_compiler
@pytest.mark.parametrize("how", ["replaced", "symlink", "no_marker", "old_marker", "forged_listing"])
def test_a_planted_library_is_never_loaded(toy_cache, tmp_path, how):
    gen, cache, entry, library = _fresh_copy(toy_cache, tmp_path)
    planted = _planted_library(tmp_path)
    ran = tmp_path / "planted-ran"
    marker = entry / "COMPLETE"
    if how == "replaced":                       # same name, the old marker: the hash differs
        shutil.copy(planted, library)
    elif how == "symlink":                      # a link to it under the expected name
        library.unlink()
        library.symlink_to(planted)
    elif how == "no_marker":                    # an entry folder made by hand
        shutil.rmtree(entry)
        entry.mkdir()
        shutil.copy(planted, library)
    elif how == "old_marker":                   # what modelgen wrote before it recorded hashes
        shutil.copy(planted, library)
        marker.write_text(json.dumps({"cflags": list(build.CFLAGS), "compiler": "cc"}))
    else:                                       # a marker that does not list the library at all
        shutil.copy(planted, library)
        record = json.loads(marker.read_text())
        del record["artifacts"][library.name]
        marker.write_text(json.dumps(record))
    env = dict(os.environ, MODELGEN_PLANTED=str(ran))
    proc, got = _load_toy(gen, cache, env=env)
    assert proc.returncode == 0, proc.stderr
    assert not ran.exists(), "the planted library was loaded"
    assert got["compiled"] is True and "is not usable" in got["warnings"][0]
    assert not library.is_symlink() and _entries(cache) == [entry.name]


def _hanging_compiler(tmp_path) -> Path:
    """A compiler wrapper that, when MODELGEN_TEST_HANG names a file, touches it and hangs in the real compile."""
    cc = tmp_path / "cc-wrapper"
    real = shlex.join(build.find_compiler())
    cc.write_text('#!/bin/sh\ncase " $* " in *" -shared "*)\n'
                  '    if [ -n "$MODELGEN_TEST_HANG" ]; then touch "$MODELGEN_TEST_HANG"; sleep 120; fi\n'
                  '    if [ -n "$MODELGEN_TEST_SLOW" ]; then sleep "$MODELGEN_TEST_SLOW"; fi\n'
                  '    [ -n "$MODELGEN_TEST_LOG" ] && echo "$*" >> "$MODELGEN_TEST_LOG";;\nesac\n'
                  f'exec {real} "$@"\n')
    cc.chmod(0o755)
    return cc


@needs_compiler
def test_a_build_killed_mid_compile_leaves_nothing_that_breaks_the_next_load(toy_cache, tmp_path):
    gen, cache = toy_cache[0], tmp_path / "cache"
    cc, started = _hanging_compiler(tmp_path), tmp_path / "started"
    env = dict(os.environ, CC=str(cc), MODELGEN_TEST_HANG=str(started))
    proc = subprocess.Popen([sys.executable, "-c", _LOAD_TOY, str(gen), str(cache), _TOY_FLAGS], cwd=SOURCE_TREE,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while not started.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert started.exists(), "the build never reached the compiler"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)          # the interpreter and the compiler it runs
        proc.wait()
    assert [p for p in cache.iterdir() if p.name.startswith(".build-toy-")]   # what a killed build leaves
    assert not [p for p in cache.iterdir() if p.name.startswith("toy-")]
    del env["MODELGEN_TEST_HANG"]
    proc, got = _load_toy(gen, cache, env=env)
    assert proc.returncode == 0, proc.stderr
    assert got["compiled"] is True and got["warnings"] == []
    assert not [p for p in cache.iterdir() if p.name.startswith((".build-", ".trash-"))]


@needs_compiler
def test_a_half_built_entry_without_a_marker_is_rebuilt(toy_cache, tmp_path):
    """A folder with files but no marker (ENOTEMPTY for a plain rename) is moved aside and rebuilt."""
    gen, cache, entry, library = _fresh_copy(toy_cache, tmp_path)
    (entry / "COMPLETE").unlink()
    (entry / "extra").mkdir()
    (entry / "extra" / "file").write_text("x")
    proc, got = _load_toy(gen, cache)
    assert proc.returncode == 0, proc.stderr
    assert got["compiled"] is True and "no completion marker" in got["warnings"][0]
    assert not (entry / "extra").exists() and _entries(cache) == [entry.name]


def test_stale_build_folders_are_removed_once_their_build_is_gone(tmp_path):
    (tmp_path / ".build-toy-0123456789abcdef-x1y2").mkdir()
    (tmp_path / ".trash-toy-0123456789abcdef-zz").mkdir()
    (tmp_path / ".build-other-fedcba9876543210-q").mkdir()
    with cachemod.entry_lock(tmp_path, "other-fedcba9876543210"):     # a live build of another entry
        proc = subprocess.run([sys.executable, "-c", "import sys; from pathlib import Path; "
                               "from modelgen.codegen import cache; "
                               "print(sorted(p.name for p in cache.clean_stale(Path(sys.argv[1]))))", str(tmp_path)],
                              capture_output=True, text=True, cwd=SOURCE_TREE)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "['.build-toy-0123456789abcdef-x1y2', '.trash-toy-0123456789abcdef-zz']"
    assert (tmp_path / ".build-other-fedcba9876543210-q").is_dir()


@needs_compiler
def test_two_concurrent_loads_of_one_model_both_load_and_agree(toy_cache, tmp_path):
    gen, cache = toy_cache[0], tmp_path / "cache"
    # a slow compile, so that the second process arrives while the first one builds
    env = dict(os.environ, CC=str(_hanging_compiler(tmp_path)), MODELGEN_TEST_SLOW="2")
    procs = [subprocess.Popen([sys.executable, "-c", _LOAD_TOY, str(gen), str(cache), _TOY_FLAGS], cwd=SOURCE_TREE,
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in outs]
    got = [json.loads(out.splitlines()[-1]) for out, _ in outs]
    assert got[0]["dx"] == got[1]["dx"]
    np.testing.assert_allclose(got[0]["dx"], _toy_reference(), rtol=1e-13, atol=1e-13)
    assert sorted(g["compiled"] for g in got) == [False, True]      # one built it, the other waited and loaded it
    entry, = [p for p in cache.iterdir() if p.name.startswith("toy-")]
    cachemod.verify(entry)
    assert not [p for p in cache.iterdir() if p.name.startswith((".build-", ".trash-"))]


@pytest.mark.parametrize("where", ["proc", "sys", "file", "under_file"])
def test_an_unwritable_cache_is_one_line_naming_MODELGEN_CACHE(toy_cache, tmp_path, monkeypatch, where):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    path = {"proc": "/proc/modelgen-cache", "sys": "/sys/modelgen-cache", "file": str(blocker),
            "under_file": str(blocker / "cache")}[where]
    monkeypatch.setenv("MODELGEN_CACHE", path)
    if not HAVE_COMPILER:
        pytest.skip("no C compiler found (install gcc; CI has one)")
    with pytest.raises(BuildError) as err:
        build.compile_model("toy", toy_cache[0])
    message = str(err.value)
    assert "\n" not in message and "MODELGEN_CACHE" in message and path in message
    assert not Path("/proc/modelgen-cache").exists()


@needs_compiler
def test_an_unwritable_cache_from_the_command_line(tmp_path):
    env = dict(os.environ, MODELGEN_CACHE="/proc/modelgen-cache")
    proc = subprocess.run([sys.executable, "-m", "modelgen", "build", "--model", "vehicle7dof", "--output",
                           str(tmp_path / "gen")], capture_output=True, text=True, cwd=SOURCE_TREE, env=env)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    line, = proc.stderr.splitlines()
    assert line.startswith("python -m modelgen build: error: cannot write the build cache /proc/modelgen-cache")
    assert "MODELGEN_CACHE" in line


# The compiler: $CC honoured, a compiler that makes nothing ----------------------------

@needs_compiler
def test_CC_is_the_compiler_that_runs(toy_cache, tmp_path, monkeypatch):
    log = tmp_path / "cc.log"
    monkeypatch.setenv("CC", str(_hanging_compiler(tmp_path)))
    monkeypatch.setenv("MODELGEN_TEST_LOG", str(log))
    folder, _, compiled = build.compile_model("toy", toy_cache[0], tmp_path / "cache", cflags=TOY_CFLAGS)
    assert compiled and "-shared" in log.read_text()
    monkeypatch.setenv("CC", "no-such-cc --flag")
    with pytest.raises(BuildError, match=r"\$CC is 'no-such-cc --flag', which is not a command"):
        build.find_compiler()


@needs_compiler
@pytest.mark.parametrize("cc", ["/bin/true", "garbage"])
def test_a_compiler_that_makes_no_library_is_a_build_error_and_leaves_no_entry(toy_cache, tmp_path, monkeypatch,
                                                                                  cc):
    if cc == "garbage":                         # exits 0 and writes a text file where the library goes
        script = tmp_path / "garbage-cc"
        script.write_text('#!/bin/sh\nwhile [ $# -gt 0 ]; do [ "$1" = -o ] && echo hello > "$2"; shift; done\n')
        script.chmod(0o755)
        cc = str(script)
    monkeypatch.setenv("CC", cc)
    cache = tmp_path / "cache"
    with pytest.raises(BuildError, match="exited with status 0 but wrote (no library|a file that is not a shared library)"):
        build.compile_model("toy", toy_cache[0], cache, cflags=TOY_CFLAGS)
    assert _entries(cache) == []


# Stale generated sources and a damaged render cache -------------------------------

@needs_compiler
def test_stale_generated_sources_are_not_compiled(tmp_path, monkeypatch):
    monkeypatch.setitem(build.MODELS, "toy", lambda: toy_model(scale=2.0))     # the model changed since
    build.generate([toy_model()], tmp_path / "gen")                             # these files were generated
    with pytest.warns(RuntimeWarning, match="does not match the model 'toy' and the templates"):
        ext = build.load_extension("toy", tmp_path / "gen", tmp_path / "cache", cflags=TOY_CFLAGS, verbose=False)
    fresh = render(toy_model(scale=2.0))
    assert (ext.path.parent / "toy_model.c").read_text() == fresh["toy_model.c"]
    assert ext.meta["defaults"][0] == 8.0
    # current files load without a warning
    build.generate(["toy"], tmp_path / "gen2", cache_dir=tmp_path / "cache")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert build.load_extension("toy", tmp_path / "gen2", tmp_path / "cache", cflags=TOY_CFLAGS,
                                    verbose=False).path == ext.path


def test_a_damaged_render_cache_is_rendered_again(tmp_path, monkeypatch):
    monkeypatch.setitem(build.MODELS, "toy", toy_model)
    first = rendercache.rendered("toy", cache_dir=tmp_path)
    path, = tmp_path.glob("render-toy-*.json")
    path.write_text(path.read_text().replace("dx[0] = x[1];", "dx[0] = x[0];"))
    with pytest.warns(RuntimeWarning, match="cached rendering .* is not usable"):
        assert rendercache.rendered("toy", cache_dir=tmp_path) == first
    assert rendercache.rendered("toy", cache_dir=tmp_path) == first      # rewritten, and valid again


def test_the_render_key_follows_what_the_rendering_depends_on(tmp_path, monkeypatch):
    monkeypatch.setitem(build.MODELS, "toy", toy_model)
    key = rendercache.render_key("toy")
    templates = copy_templates(tmp_path)
    assert rendercache.render_key("toy", templates) == key
    (templates / "model.c.j2").write_text((templates / "model.c.j2").read_text() + "\n")
    assert rendercache.render_key("toy", templates) != key
    monkeypatch.setattr(rendercache, "_sympy_version", lambda: "0.0")
    assert rendercache.render_key("toy") != key
    files = {p.relative_to(PACKAGE).as_posix() for p in rendercache._rendering_sources()}
    assert {"symbolic/vehicle7dof.py", "symbolic/registry.py", "codegen/render.py", "codegen/constants.py",
            "parameters.py"} <= files
    assert not {"simulation/simulate.py", "codegen/build.py", "report/document.py"} & files
