"""The figure cache: a figure is reused only for the same kind, data, drawing code and settings, and only once verified."""

import numpy as np
import pytest

from modelgen.report import figcache
from modelgen.report.workers import Workers


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("MODELGEN_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _figure(scale=1.0):
    t = np.linspace(0.0, 1.0, 201)
    return {"t": t, "series": {"a": scale * np.sin(7 * t), "b": 0.3 * np.cos(3 * t)}, "title": "a test",
            "ylabel": "y (m)"}


def test_a_figure_is_drawn_once_then_copied_and_the_copy_is_what_drawing_gives(cache_dir, tmp_path):
    pool = Workers(0, figure_cache=True)
    pool.draw("time_history", tmp_path / "first.png", **_figure())
    pool.draw("time_history", tmp_path / "second.png", **_figure())
    assert (pool.drawn, pool.reused) == (1, 1)
    Workers(0).draw("time_history", tmp_path / "fresh.png", **_figure())       # no cache: drawn
    assert (tmp_path / "second.png").read_bytes() == (tmp_path / "fresh.png").read_bytes()
    pool.draw("time_history", tmp_path / "other.png", **_figure(scale=1.5))   # other data: drawn
    assert (pool.drawn, pool.reused) == (2, 1)


def test_the_workers_keep_what_they_draw(cache_dir, tmp_path):
    pool = Workers(1, figure_cache=True)
    try:
        pool.draw("time_history", tmp_path / "there.png", **_figure())
        pool.finish()
    finally:
        pool.close()
    here = Workers(0, figure_cache=True)
    here.draw("time_history", tmp_path / "here.png", **_figure())
    assert (here.drawn, here.reused) == (0, 1)
    assert (tmp_path / "here.png").read_bytes() == (tmp_path / "there.png").read_bytes()


def test_a_corrupted_or_incomplete_entry_is_refused_and_drawn_again(cache_dir, tmp_path):
    Workers(0, figure_cache=True).draw("time_history", tmp_path / "first.png", **_figure())
    key = figcache.figure_key("time_history", _figure())
    png = figcache.figure_folder() / f"{key}.png"
    good = png.read_bytes()
    png.write_bytes(good[:-100] + bytes(100))                          # same size, other bytes
    pool = Workers(0, figure_cache=True)
    with pytest.warns(RuntimeWarning, match="does not match the sha256"):
        pool.draw("time_history", tmp_path / "again.png", **_figure())
    assert (pool.drawn, pool.reused) == (1, 0)
    assert (tmp_path / "again.png").read_bytes() == good and png.read_bytes() == good     # redrawn, replaced
    (figcache.figure_folder() / f"{key}.json").unlink()                # the record is written last: no entry
    assert not figcache.fetch(key, tmp_path / "none.png") and not (tmp_path / "none.png").exists()


def test_the_key_follows_the_kind_the_data_its_order_and_the_drawing_code(cache_dir, tmp_path, monkeypatch):
    base = figcache.figure_key("time_history", _figure())
    assert base == figcache.figure_key("time_history", _figure())
    assert base != figcache.figure_key("frequency_response", _figure())
    changed = _figure()
    changed["t"] = changed["t"].copy()
    changed["t"][100] = np.nextafter(changed["t"][100], 1.0)           # one value, by one ulp
    assert base != figcache.figure_key("time_history", changed)
    swapped = _figure()
    swapped["series"] = dict(reversed(list(swapped["series"].items())))   # the legend's order
    assert base != figcache.figure_key("time_history", swapped)
    assert base != figcache.figure_key("time_history", {**_figure(), "title": "another"})
    assert figcache.figure_key("time_history", {**_figure(), "title": object()}) is None   # not describable
    digest = figcache._drawing_digest()
    monkeypatch.setattr(figcache, "_drawing_digest", lambda: digest)
    assert figcache.figure_key("time_history", _figure()) == base     # the same code: the same key
    monkeypatch.setattr(figcache, "_drawing_digest", lambda: digest[::-1])
    assert figcache.figure_key("time_history", _figure()) != base


def test_the_drawing_code_is_figures_py_and_all_it_imports(tmp_path, monkeypatch):
    """Not figures.py alone: the vehicles' names and the frequency responses it draws come from modules it
    imports, whose edits must redraw; an edit to any of them changes the digest."""
    from modelgen.codegen import rendercache
    from modelgen.codegen.rendercache import PACKAGE, package_sources
    names = {p.relative_to(PACKAGE).as_posix() for p in package_sources((figcache._DRAWING_ROOT,))}
    assert {"report/figures.py", "report/page.py", "thesis/vehicles.py", "linear/frequency.py"} <= names
    sources = package_sources((figcache._DRAWING_ROOT,))
    vehicles = next(p for p in sources if p.relative_to(PACKAGE).as_posix() == "thesis/vehicles.py")
    copy = tmp_path / "vehicles.py"
    copy.write_bytes(vehicles.read_bytes())
    monkeypatch.setattr(rendercache, "package_sources", lambda roots: [copy if p == vehicles else p for p in sources])
    digest = figcache._drawing_digest.__wrapped__
    before = digest()
    assert digest() == before                                          # the same code: the same digest
    copy.write_bytes(vehicles.read_bytes() + b"\n# edited\n")
    assert digest() != before


def test_a_matplotlibrc_in_the_current_folder_changes_the_key(cache_dir, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = figcache.figure_key("time_history", _figure())
    (tmp_path / "matplotlibrc").write_text("lines.linewidth: 3\n")
    assert figcache.figure_key("time_history", _figure()) != base
    (tmp_path / "matplotlibrc").unlink()
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)                                           # no rc file there either: the same key
    assert figcache.figure_key("time_history", _figure()) == base


def test_figure_cache_must_be_a_bool():
    from modelgen.errors import ParameterError
    with pytest.raises(ParameterError, match="`figure_cache` must be True or False"):
        Workers(0, figure_cache="yes")
