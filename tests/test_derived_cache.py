"""The derivation cache (modelgen.codegen.derived) and what the report reuses from it: verified, keyed by the code."""

import pickle
import shutil
import warnings

import numpy as np
import pytest

from modelgen.codegen import build, derived, rendercache
from modelgen.errors import ParameterError

ROOTS = ("modelgen.parameters",)


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


class _Counting:
    def __init__(self):
        self.calls = 0

    def __call__(self, a, b=1.0):
        self.calls += 1
        return {"sum": a + b, "array": np.arange(3.0) * a}


def _entry(cache_dir):
    return sorted((cache_dir / "derived").glob("*.pickle"))


def test_a_result_is_computed_once_and_then_loaded(cache_dir):
    compute = _Counting()
    first = derived.cached("probe", ROOTS, compute, 2.0, b=3.0)
    again = derived.cached("probe", ROOTS, compute, 2.0, b=3.0)
    assert compute.calls == 1
    assert again["sum"] == first["sum"] == 5.0 and np.array_equal(again["array"], first["array"])
    assert len(_entry(cache_dir)) == 1


def test_a_corrupted_entry_is_refused_and_computed_again(cache_dir):
    compute = _Counting()
    derived.cached("probe", ROOTS, compute, 2.0)
    (entry,) = _entry(cache_dir)
    good = entry.read_bytes()
    planted = pickle.dumps({"sum": -1.0, "array": np.zeros(3)})          # a valid pickle, not the recorded one
    entry.write_bytes(planted)
    with pytest.warns(RuntimeWarning, match="does not match the sha256"):
        result = derived.cached("probe", ROOTS, compute, 2.0)
    assert result["sum"] == 3.0 and compute.calls == 2
    assert entry.read_bytes() == good                                     # replaced by the recomputed one
    entry.write_bytes(good[: len(good) // 2])                             # truncated
    with pytest.warns(RuntimeWarning, match="not usable"):
        assert derived.cached("probe", ROOTS, compute, 2.0)["sum"] == 3.0
    assert compute.calls == 3


def test_an_entry_that_is_a_symbolic_link_is_refused_even_with_the_recorded_content(cache_dir, tmp_path):
    compute = _Counting()
    derived.cached("probe", ROOTS, compute, 2.0)
    (entry,) = _entry(cache_dir)
    elsewhere = tmp_path / "elsewhere.pickle"
    elsewhere.write_bytes(entry.read_bytes())
    entry.unlink()
    entry.symlink_to(elsewhere)
    with pytest.warns(RuntimeWarning, match="not usable"):
        assert derived.cached("probe", ROOTS, compute, 2.0)["sum"] == 3.0
    assert compute.calls == 2


def test_an_entry_without_its_record_is_computed_again(cache_dir):
    compute = _Counting()
    derived.cached("probe", ROOTS, compute, 2.0)
    for record in (cache_dir / "derived").glob("*.json"):
        record.unlink()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        derived.cached("probe", ROOTS, compute, 2.0)
    assert compute.calls == 2


def test_the_key_changes_with_the_arguments_the_name_and_the_code(tmp_path, monkeypatch):
    key = derived.derivation_key("probe", ROOTS, (2.0,), {"b": 3.0})
    assert key == derived.derivation_key("probe", ROOTS, (2.0,), {"b": 3.0})
    assert key != derived.derivation_key("probe", ROOTS, (2.5,), {"b": 3.0})
    assert key != derived.derivation_key("probe", ROOTS, (2.0,), {"b": 3.5})
    assert key != derived.derivation_key("other", ROOTS, (2.0,), {"b": 3.0})
    assert key != derived.derivation_key("probe", ("modelgen.errors",), (2.0,), {"b": 3.0})
    # an edit of a source the result is computed by (a copy of the package's module, edited)
    source = tmp_path / "parameters.py"
    source.write_bytes((derived.PACKAGE / "parameters.py").read_bytes())
    monkeypatch.setattr(derived, "PACKAGE", tmp_path)
    monkeypatch.setattr(derived, "package_sources", lambda roots: [source])
    before = derived.derivation_key("probe", ROOTS, (2.0,), {"b": 3.0})
    source.write_bytes(source.read_bytes() + b"\n# edited\n")
    assert derived.derivation_key("probe", ROOTS, (2.0,), {"b": 3.0}) != before


def test_arguments_and_roots_the_key_cannot_describe_are_refused(cache_dir):
    with pytest.raises(ParameterError, match="`args` of a cached derivation must be a number"):
        derived.derivation_key("probe", ROOTS, (object(),))
    with pytest.raises(ParameterError, match="`b` of a cached derivation"):
        derived.derivation_key("probe", ROOTS, (), {"b": np.zeros(2)})
    with pytest.raises(ParameterError, match="`roots` must name modules of the package"):
        derived.derivation_key("probe", ("numpy",))
    with pytest.raises(ParameterError, match="names no module of the package"):
        derived.derivation_key("probe", ("modelgen.no_such_module",))
    with pytest.raises(ParameterError, match="`name` must be a word"):
        derived.derivation_key("../escape", ROOTS)
    assert not (cache_dir / "derived").exists()


def test_the_cached_model_matrices_are_the_derived_ones(cache_dir, monkeypatch):
    from modelgen.symbolic.vehicle7dof import Vehicle7DOF, vehicle7dof
    from modelgen.thesis import derivations

    calls = []
    derive = derivations._derive
    monkeypatch.setattr(derivations, "_derive", lambda: calls.append(1) or derive())
    model = vehicle7dof()
    saved = {name: model.__dict__.pop(name) for name in derivations.DERIVED if name in model.__dict__}
    try:
        derivations.use_cached_matrices()                  # derived (the cache is empty) and kept
        for name in derivations.DERIVED:
            model.__dict__.pop(name)
        derivations.use_cached_matrices()                  # loaded
        assert len(calls) == 1 and len(list((cache_dir / "derived").glob("vehicle7dof-matrices-*.pickle"))) == 1
        fresh = Vehicle7DOF()
        for name in derivations.DERIVED:
            got, want = getattr(model, name), getattr(fresh, name)
            for g, w in zip(got if isinstance(got, tuple) else (got,), want if isinstance(want, tuple) else (want,)):
                if hasattr(w, "expr"):
                    assert g.expr == w.expr and (g.name, g.rows, g.cols) == (w.name, w.rows, w.cols), name
                    assert g.catalogue is model.catalogue                      # usable with the model's parameters
                    np.testing.assert_array_equal(g.numeric(), w.numeric())
                else:
                    assert g == w, name
    finally:
        for name in derivations.DERIVED:
            model.__dict__.pop(name, None)
        model.__dict__.update(saved)


def test_a_registered_model_and_its_sensitivity_model_render_as_rendered_afresh(cache_dir, tmp_path, monkeypatch):
    from modelgen.codegen.render import render
    from modelgen.symbolic.sensitivity import SensitivityModel, sensitivity_model
    from modelgen.symbolic.vehicle7dof import vehicle7dof

    model = vehicle7dof()
    sens = sensitivity_model(model, ("c_f",), ("F_a",))
    for m in (model, sens):
        build._RENDERED.pop((id(m), str(build.TEMPLATES)), None)
        fresh = {f: text.encode("utf-8") for f, text in render(m).items()}
        assert build.model_sources(m) == fresh
        build._RENDERED.pop((id(m), str(build.TEMPLATES)), None)
        assert build.model_sources(m) == fresh                # from the cache this time
    assert len(list((cache_dir / "derived").glob("render-sensitivity-*.pickle"))) == 1
    # the key follows the templates, which lie outside the package: an edited template renders afresh
    key = lambda: derived.derivation_key("render-sensitivity", rendercache._SENSITIVITY_RENDER_ROOTS,
                                         (rendercache.render_key(model.name), model.name, ("c_f",), ("F_a",)))
    before = key()
    templates = tmp_path / "templates"
    shutil.copytree(build.TEMPLATES, templates)
    (templates / "model.c.j2").write_text((templates / "model.c.j2").read_text() + "\n{# edited #}\n")
    original = rendercache.render_key
    monkeypatch.setattr(rendercache, "render_key", lambda name, t=rendercache.TEMPLATES: original(name, templates))
    assert key() != before
    assert rendercache._is_registered(model) and rendercache._is_registered_sensitivity(sens)
    other = SensitivityModel(model, ("c_f",), ("F_a",))      # not the one sensitivity_model cached: still its base's
    assert rendercache._is_registered_sensitivity(other)
    assert not rendercache._is_registered(sens)
