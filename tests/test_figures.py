"""Figures: each kind writes a readable PNG; unknown names and unwritable paths are refused."""

import os

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
from matplotlib.image import imread  # noqa: E402

from modelgen.errors import ParameterError  # noqa: E402
from modelgen.report.figures import (STATED_MODES_HZ, THESIS_FIGURES, draw, frequency_response_figure,  # noqa: E402
                              sweep_figure, thesis_figure, time_history_figure)

PNG = b"\x89PNG\r\n\x1a\n"


def _is_png(path):
    with open(path, "rb") as fh:
        assert fh.read(8) == PNG
    img = imread(path)
    assert img.shape[0] > 300 and img.shape[1] > 500
    assert img[..., :3].std() > 0.05           # not blank


def test_frequency_response_figure(tmp_path):
    f = np.geomspace(0.1, 20, 200)
    out = frequency_response_figure(f, {"σ = 0°": 1 / (1 + f), "σ = 90°": 2 / (1 + f ** 2)}, tmp_path / "fr.png",
                                    title="test", ylabel="|H'| (m/m)")
    assert out == tmp_path / "fr.png"
    _is_png(out)


def test_time_history_and_sweep_figures(tmp_path):
    t = np.linspace(0, 3, 300)
    _is_png(time_history_figure(t, {"vehicle 1": np.sin(5 * t), "vehicle 2": 0.5 * np.sin(5 * t)},
                                tmp_path / "th.png", ylabel="bounce z (m)"))
    x = np.array([0.01, 0.1, 1.0])
    _is_png(sweep_figure(x, {"peak roll": [95, 80, 10], "peak pitch": [99, 90, 40]}, tmp_path / "sw.png"))


def test_thesis_frequency_figure_is_drawn_from_the_vehicle(tmp_path):
    _is_png(thesis_figure("3.3", tmp_path / "fig3_3.png", frequencies=np.geomspace(0.1, 20, 150)))


def test_every_figure_of_the_thesis_is_listed():
    expected = ([f"3.{i}" for i in range(3, 16)] + [f"4.{i}" for i in range(1, 18) if i != 9]
                + [f"5.{i}" for i in range(2, 12)] + [f"6.{i}" for i in range(2, 17)])
    assert sorted(THESIS_FIGURES) == sorted(expected)
    assert set(STATED_MODES_HZ.values()) == {0.91, 1.31, 1.38, 6.46, 8.71}


def test_unknown_figure_names_are_refused(tmp_path):
    with pytest.raises(ParameterError, match="unknown figure kind 'pie'"):
        draw("pie", tmp_path / "x.png")
    with pytest.raises(ParameterError, match="unknown figure '9.9'"):
        thesis_figure("9.9", tmp_path / "x.png")
    with pytest.raises(ParameterError, match="time_history_figure"):
        thesis_figure("3.11", tmp_path / "x.png")


def test_draw_dispatches_and_checks_data(tmp_path):
    t = np.linspace(0, 1, 10)
    _is_png(draw("time_history", tmp_path / "d.png", t=t, series={"a": np.cos(40 * t)}))
    with pytest.raises(ParameterError, match="time_history"):
        draw("time_history", tmp_path / "d.png", t=t, colours={})
    with pytest.raises(ParameterError, match="10 points"):
        draw("time_history", tmp_path / "d.png", t=t, series={"a": [1.0, 2.0]})


def test_unwritable_or_wrong_paths_are_refused(tmp_path):
    f = np.geomspace(0.1, 20, 10)
    with pytest.raises(ParameterError, match="does not exist"):
        frequency_response_figure(f, {"a": f}, tmp_path / "missing" / "x.png")
    with pytest.raises(ParameterError, match=".png"):
        frequency_response_figure(f, {"a": f}, tmp_path / "x.svg")
    locked = tmp_path / "locked"
    locked.mkdir()
    # Root can write anywhere, so a read-only folder is simulated by what os.access answers for it.
    real_access = os.access
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(os, "access", lambda p, mode, **kw: False if str(p) == str(locked) else real_access(p, mode, **kw))
        with pytest.raises(ParameterError, match="cannot be written"):
            frequency_response_figure(f, {"a": f}, locked / "x.png")
    assert not (locked / "x.png").exists()
