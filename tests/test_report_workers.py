"""The report's worker processes: figures and stages done there are those done in the calling process."""

import numpy as np
import pytest

from modelgen.errors import ParameterError
from modelgen.report import sections
from modelgen.report.workers import Workers


def _figure():
    t = np.linspace(0.0, 1.0, 201)
    return {"t": t, "series": {"a": np.sin(7 * t), "b": 0.3 * np.cos(3 * t)}, "title": "a test", "ylabel": "y (m)"}


def test_a_figure_drawn_by_a_worker_is_the_one_drawn_here(tmp_path):
    here, there = tmp_path / "here.png", tmp_path / "there.png"
    Workers(0).draw("time_history", here, **_figure())
    pool = Workers(2)
    try:
        assert pool.draw("time_history", there, **_figure()) == there
        pool.finish()
    finally:
        pool.close()
    assert there.read_bytes() == here.read_bytes()
    assert pool.drawn == 1


def test_bad_figure_data_is_refused_when_the_workers_are_waited_for(tmp_path):
    pool = Workers(1)
    try:
        data = _figure()
        data["series"] = {"short": np.zeros(3)}
        pool.draw("time_history", tmp_path / "bad.png", **data)
        with pytest.raises(ParameterError, match="curve 'short' of `series` must be 1-D with 201 points"):
            pool.finish()
    finally:
        pool.close()
    assert not (tmp_path / "bad.png").exists()


def test_unknown_kinds_and_worker_counts_are_refused_at_once(tmp_path):
    with pytest.raises(ParameterError, match="unknown figure kind 'pie'"):
        Workers(1).draw("pie", tmp_path / "x.png")
    for bad in (-1, 1.5, True, "2"):
        with pytest.raises(ParameterError, match="`workers` must be a whole number >= 0"):
            Workers(bad)


def test_a_stage_run_by_a_worker_gives_the_sections_it_gives_here(tmp_path):
    ctx = sections.Context(tmp_path, "thesis")
    here = sections.stage_random(ctx)
    pool = Workers(1)
    try:
        there, seconds = pool.stage(sections.stage_random, ctx).result()
    finally:
        pool.close()
    assert repr(there) == repr(here) and seconds > 0
    assert all(func in dict(sections.STAGES).values() for func in sections.APART)
