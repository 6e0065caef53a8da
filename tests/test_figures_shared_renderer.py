"""Figures share a process's Agg renderers: a figure drawn after others is the one drawn alone in a new process."""

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from modelgen.report import figures  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _specs():
    """Three figures of the two sizes, log and linear axes, mathtext tick labels, a legend at 'best', a note."""
    f = np.geomspace(0.1, 20, 160)
    t = np.linspace(0.0, 2.0, 401)
    x = np.array([0.01, 0.03, 0.1, 0.3, 1.0])
    return {
        "fr.png": ("frequency_response", {"frequencies": f, "title": "Figure 9.1: a family",
                                          "curves": {"σ = 0°": 1 / (1 + f ** 2), "σ = 90°": 3 / (1 + f),
                                                     "σ = 180°": 0.0 * f}}),
        "th.png": ("time_history", {"t": t, "series": {"a": np.sin(7 * t) * np.exp(-t), "b": 0.2 * np.cos(3 * t)},
                                    "title": "Figure 9.2: two curves", "ylabel": "pitch θ (rad)"}),
        "sw.png": ("sweep", {"x": x, "series": {"peak roll": [99, 97, 90, 60, 12], "J2": [101, 104, 103, 80, 30]},
                             "note": "Above 100%: J2 improves more than with the ideal actuator.",
                             "title": "Figure 9.3: a sweep"}),
    }


def _alone(name, tmp_path):
    """The bytes of figure ``name`` drawn by a new Python process that draws nothing else."""
    out = tmp_path / f"alone-{name}"
    code = ("import json, sys, numpy as np\n"
            "sys.path.insert(0, sys.argv[1])\n"
            "from tests.test_figures_shared_renderer import _specs\n"
            "from modelgen.report import figures\n"
            "kind, data = _specs()[sys.argv[2]]\n"
            "figures.draw(kind, sys.argv[3], **data)\n"
            "print(json.dumps(len(figures._renderers())))\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-c", code, str(ROOT), name, str(out)], capture_output=True, text=True,
                          env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == 2        # its figure's size at the layout's and at the PNG's resolution
    return out.read_bytes()


def test_figures_drawn_in_turn_are_those_drawn_alone(tmp_path):
    specs = _specs()
    alone = {name: _alone(name, tmp_path) for name in specs}
    for order in (["fr.png", "th.png", "sw.png"], ["sw.png", "fr.png", "th.png", "fr.png"]):
        for k, name in enumerate(order):
            kind, data = specs[name]
            path = tmp_path / f"{k}-{name}"
            figures.draw(kind, path, **data)
            assert path.read_bytes() == alone[name], f"{name} drawn after {order[:k]} differs from it drawn alone"
    # one renderer for each size at each resolution (the layout's 100 dpi, the PNG's 110), used by every figure
    assert {(720, 460, 100.0), (792, 506, 110), (720, 420, 100.0), (792, 462, 110)} <= set(figures._renderers())


def test_a_figure_that_failed_midway_leaves_the_next_one_as_drawn_alone(tmp_path, monkeypatch):
    specs = _specs()
    alone = _alone("th.png", tmp_path)
    kind, data = specs["th.png"]
    import matplotlib.legend

    def broken(self, *args, **kwargs):
        raise RuntimeError("a legend that fails while the figure is drawn")

    with monkeypatch.context() as m:
        m.setattr(matplotlib.legend.Legend, "draw", broken)
        with pytest.raises(RuntimeError, match="a legend that fails"):
            figures.draw(kind, tmp_path / "broken.png", **data)
    figures.draw(kind, tmp_path / "after.png", **data)
    assert (tmp_path / "after.png").read_bytes() == alone


def test_each_thread_draws_with_renderers_of_its_own(tmp_path):
    kind, data = _specs()["th.png"]
    figures.draw(kind, tmp_path / "here.png", **data)
    here = figures._renderers()
    seen = {}

    def draw():
        figures.draw(kind, tmp_path / "there.png", **data)
        seen["renderers"] = figures._renderers()

    thread = threading.Thread(target=draw)
    thread.start()
    thread.join()
    assert set(seen["renderers"]) == {(720, 420, 100.0), (792, 462, 110)}
    assert not {id(r) for r in seen["renderers"].values()} & {id(r) for r in here.values()}
    assert (tmp_path / "there.png").read_bytes() == (tmp_path / "here.png").read_bytes()
