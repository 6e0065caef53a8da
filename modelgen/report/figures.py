"""The figures of the thesis drawn with matplotlib (headless): frequency-response families, time histories, sweeps."""

from __future__ import annotations

import os
import re
import textwrap
import threading
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .page import format_fixed
from ..linear import frequency as fr
from ..thesis import sweeps
from ..thesis.vehicles import vehicle

__all__ = [
    "FIGURE_KINDS",
    "STATED_MODES_HZ",
    "ZERO_RELATIVE",
    "THESIS_FIGURES",
    "draw",
    "frequency_response_figure",
    "time_history_figure",
    "sweep_figure",
    "thesis_figure",
    "thesis_figure_data",
    "thesis_sweep_figure",
    "thesis_sweep_data",
    "draw_sweep_figures",
    "ABOVE_IDEAL_POINTS",
    "above_ideal_note",
]

#: A frequency-response curve whose largest value is at most this fraction of the figure's largest is
#: zero up to round-off (the roll of the symmetric car with both sides in phase: about 1e-11).
ZERO_RELATIVE = 1e-9

#: The natural frequencies the thesis states in section 3.3, Hz, with the label drawn for each.
STATED_MODES_HZ = {"pitch": 0.91, "roll": 1.31, "bounce": 1.38, "front hop": 6.46, "rear hop": 8.71}


#: Words a title must not be broken after: "vehicle 1", "Figure 5.10", "τ_h = 0.1 s" stay on one line.
_KEEP_TOGETHER = re.compile(r"(\b(?:vehicles?|Figure|tyres?)|=) (?=[\d(])|(?<=\S) (?==)|(?<=\d) (?=(?:s|Hz|ms)\b)")


def _wrap(title, width=80):
    """Titles wrapped to the figure's width, keeping the line breaks they already have.

    A number stays with the word before it and its unit ("vehicle 1", "τ_h = 0.1 s"): those spaces are
    no-break spaces, which :mod:`textwrap` does not break at and matplotlib draws as spaces.
    """
    return "\n".join(textwrap.fill(_KEEP_TOGETHER.sub(lambda m: m.group(0).replace(" ", "\u00a0"), line), width)
                     for line in str(title).splitlines())


def _pyplot():
    import matplotlib
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    return plt


_THREAD = threading.local()
_CANVAS = []


def _renderers() -> dict:
    """The calling thread's Agg renderers by ``(width px, height px, dpi)``, shared by the figures it draws.

    One set a thread, as matplotlib keeps its fonts: two threads drawing at once never share a buffer.
    """
    if not hasattr(_THREAD, "renderers"):
        _THREAD.renderers = {}
    return _THREAD.renderers


def _canvas_class():
    """``FigureCanvasAgg`` drawing with the thread's renderers (:func:`_renderers`); the class is made once.

    Agg draws a figure into a cleared renderer, so one that drew a figure of
    the same size and resolution draws the next to the same bytes. What
    sharing it keeps are the caches matplotlib ties to a renderer: the
    extents of the texts (tick labels, axis labels, legend entries: most
    figures have the same) and their mathtext layouts (a log axis's
    ``10^k``), measured once a process instead of once a figure.
    """
    if not _CANVAS:
        from matplotlib.backends.backend_agg import FigureCanvasAgg, RendererAgg

        class SharedRendererCanvas(FigureCanvasAgg):
            """An Agg canvas whose renderer of a size and resolution is the drawing thread's one."""

            def get_renderer(self):
                key = (*self.get_width_height(physical=True), self.figure.dpi)
                shared = _renderers()
                if key not in shared:
                    shared[key] = RendererAgg(*key)
                self.renderer = shared[key]
                return self.renderer

        _CANVAS.append(SharedRendererCanvas)
    return _CANVAS[0]


def _figure(figsize):
    """A new figure of ``figsize`` (inches) with one axes, on a canvas of :func:`_canvas_class` (not pyplot's)."""
    _pyplot()                        # the Agg backend, as for the figures made with pyplot
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    _canvas_class()(fig)
    return fig, fig.subplots()


def _output_path(path) -> Path:
    if path is None or str(path) == "":
        raise ParameterError("`path` is required: the PNG file to write")
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise ParameterError(f"`path` must name a .png file (got {str(p)!r})")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise ParameterError(f"the folder of `path` does not exist: {str(folder)!r}")
    if not os.access(folder, os.W_OK):
        raise ParameterError(f"the folder of `path` cannot be written: {str(folder)!r}")
    return p


def _curves(name, curves, n=None):
    if not curves:
        raise ParameterError(f"`{name}` is empty: give at least one labelled curve")
    out = {}
    for label, y in dict(curves).items():
        arr = np.asarray(y, dtype=float)
        if arr.ndim != 1 or (n is not None and arr.size != n):
            raise ParameterError(f"curve {label!r} of `{name}` must be 1-D with {n} points (got shape {arr.shape})")
        out[str(label)] = arr
    return out


def _axis(name, x):
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise ParameterError(f"`{name}` must be a 1-D array of at least two points")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"all entries of `{name}` must be finite")
    return arr


#: Margins of every figure, inches: the padding tight_layout leaves (1.08 font sizes), the height of the
#: x axis's tick labels and label, and that of a title line.
_PAD_IN, _XAXIS_IN, _TITLE_LINE_IN = 0.15, 0.47, 0.185


def _save(fig, path, plt, rect=None, right_in=_PAD_IN):
    """Lay out (leaving ``rect``'s margins free, for a note under the axes), write and close the figure.

    The margins are those ``tight_layout`` finds for these figures, computed
    directly: fixed ones for the title's lines, the x axis and the note, and
    the left one from the extent of the y axis's labels (the one part that
    depends on the data). The figure is then drawn once, by ``savefig``
    (``tight_layout`` drew it twice more).
    """
    ax = fig.axes[0]
    width, height = fig.get_size_inches()
    title = ax.get_title()
    top = _PAD_IN + (_TITLE_LINE_IN * (title.count("\n") + 1) if title else 0.0)
    bottom = _PAD_IN + _XAXIS_IN + (rect[1] * height if rect else 0.0)
    fig.subplots_adjust(left=0.1, right=1 - right_in / width, top=1 - top / height, bottom=bottom / height)
    renderer = fig.canvas.get_renderer()
    box = ax.yaxis.get_tightbbox(renderer)
    if box is not None:        # the y axis's labels reach this far left of the axes
        reach_in = (ax.get_position().x0 * width * fig.dpi - box.x0) / fig.dpi
        fig.subplots_adjust(left=(reach_in + _PAD_IN) / width)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _mark_modes(ax, f, modes):
    """Thin dashed lines at the modal frequencies, labelled along them; near ones share a label."""
    inside = sorted((fm, name) for name, fm in dict(modes or {}).items() if f[0] <= fm <= f[-1])
    groups = []
    for fm, name in inside:
        if groups and fm / groups[-1][-1][0] < 1.08:
            groups[-1].append((fm, name))
        else:
            groups.append([(fm, name)])
    for g in groups:
        for fm, _ in g:
            ax.axvline(fm, color="0.55", lw=0.7, ls="--", zorder=0)
        label = ", ".join(f"{name} {fm:g} Hz" for fm, name in g)
        ax.text(g[-1][0] * 1.015, 0.02, label, rotation=90, va="bottom", ha="left", fontsize=7, color="0.3",
                transform=ax.get_xaxis_transform(),
                bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.7})


def frequency_response_figure(frequencies, curves, path, *, title="", ylabel="|H'| (m/m)",
                              modes=STATED_MODES_HZ, logy=True, legend_title="rear lag"):
    """Magnitude against frequency for a family of phase angles (Figures 3.3-3.8, 4.1-4.3, 4.10-4.12, 5.2-5.9).

    Parameters
    ----------
    frequencies : array_like
        Hz (0.1-20 Hz in the thesis's figures), drawn on a log axis.
    curves : mapping of str to array_like
        Legend label (``"σ = 90°"``) to magnitude at each frequency.
    path : str or Path
        The PNG to write.
    title, ylabel : str
        ``ylabel`` carries the unit (``"|H'| (rad/m)"``).
    modes : mapping of str to float, optional
        Frequencies (Hz) marked with thin vertical lines and labelled: the
        stated modal frequencies by default; ``{}`` for none.
    logy : bool
        Log magnitude axis (the responses span decades).
    legend_title : str

    Returns
    -------
    Path
        ``path``.
    """
    plt = _pyplot()
    path = _output_path(path)
    f = _axis("frequencies", frequencies)
    curves = _curves("curves", curves, f.size)
    fig, ax = _figure((7.2, 4.6))
    largest = max(float(np.max(np.abs(m))) for m in curves.values())
    # A curve that is zero at every frequency (roll with the two sides in phase; round-off, 1e-9 of the
    # largest, counts as zero) has no point on a log axis, and one entirely below the axis's four decades
    # is not seen either: each is listed in the legend as what it is, with no line, instead of a line
    # that is not there.
    zero = {label for label, m in curves.items() if logy and np.max(np.abs(m)) <= ZERO_RELATIVE * largest}
    floor = None
    if logy:
        positive = np.concatenate([m[m > 0] for label, m in curves.items() if label not in zero] or [np.ones(1)])
        shown = [m for label, m in curves.items() if label not in zero and np.max(m) >= positive.max() * 1e-4]
        low = min(float(np.min(m[m > 0])) for m in shown) if shown else positive.min()
        floor = max(low, positive.max() * 1e-4) / 1.5
    for k, (label, m) in enumerate(curves.items()):
        if label in zero:
            ax.plot([], [], ls="none", marker="$0$", ms=7, color=f"C{k}", label=f"{label}: exactly 0 (not drawn)")
        elif floor is not None and np.max(m) < floor:
            ax.plot([], [], ls="none", marker="v", ms=5, color=f"C{k}",
                    label=f"{label}: at most {format_fixed(float(np.max(m)), 2)}, below the axis")
        else:
            ax.plot(f, m, lw=1.5, color=f"C{k}", label=label)
    ax.set_xscale("log")
    if floor is not None:
        ax.set_yscale("log")
        ax.set_ylim(floor, positive.max() * 1.6)
    ax.set_xlim(f[0], f[-1])
    _mark_modes(ax, f, modes)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(_wrap(title), fontsize=10)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    ax.legend(title=legend_title, fontsize=8, title_fontsize=8, loc="best")
    return _save(fig, path, plt)


def time_history_figure(t, series, path, *, title="", ylabel="bounce z (m)", xlabel="time (s)"):
    """Time histories of several vehicles on one road (Figures 3.11-3.15, 4.4-4.8, 4.13-4.17, 6.2-6.16).

    ``series`` maps a legend label (``"vehicle 1 (passive)"``) to values at
    ``t`` (s); ``ylabel`` carries the quantity and unit. Returns ``path``.
    """
    plt = _pyplot()
    path = _output_path(path)
    t = _axis("t", t)
    series = _curves("series", series, t.size)
    fig, ax = _figure((7.2, 4.2))
    styles = ["-", "--", "-.", ":"]
    for k, (label, y) in enumerate(series.items()):
        ax.plot(t, y, lw=1.4, ls=styles[k % len(styles)], label=label)
    ax.axhline(0.0, color="0.6", lw=0.5, zorder=0)
    span = t[-1] - t[0]
    # A margin before the first sample, so that a jump at t[0] (the step under the front tyres) is seen
    # off the axis, not drawn along it.
    ax.set_xlim(t[0] - 0.02 * span, t[-1])
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(_wrap(title), fontsize=10)
    ax.grid(True, lw=0.3, alpha=0.6)
    ax.legend(fontsize=8)
    return _save(fig, path, plt)


def sweep_figure(x, series, path, *, xlabel="actuator time constant τ_h (s)",
                 ylabel="improvement (% of ideal actuator's)", title="", logx=True, note=""):
    """Percent of the ideal improvement against an actuator parameter (Figures 5.5, 5.6, 5.10, 5.11).

    ``x`` is ``tau_h`` (s) or ``omega_n`` (Hz); ``series`` maps a quantity
    (``"peak roll"``, ``"J2"``) to its percentage at each ``x``; ``note`` is written under the
    axes (what a curve above 100% means, say). The "ideal actuator" line at 100% is labelled in the
    right margin, outside the curves. Returns ``path``.
    """
    plt = _pyplot()
    path = _output_path(path)
    x = _axis("x", x)
    series = _curves("series", series, x.size)
    fig, ax = _figure((7.2, 4.2))
    markers = ["o", "s", "^", "D", "v"]
    for k, (label, y) in enumerate(series.items()):
        ax.plot(x, y, marker=markers[k % len(markers)], ms=4, lw=1.4, label=label)
    if logx and np.all(x > 0):
        ax.set_xscale("log")
    ax.axhline(100.0, color="0.5", lw=0.7, ls="--", zorder=0)
    from matplotlib.transforms import blended_transform_factory
    ax.text(1.01, 100.0, "ideal\nactuator", va="center", ha="left", fontsize=7, color="0.35",
            transform=blended_transform_factory(ax.transAxes, ax.transData), clip_on=False)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(_wrap(title), fontsize=10)
    ax.grid(True, which="both", lw=0.3, alpha=0.6)
    ax.legend(fontsize=8)
    rect = None
    if note:
        text = _wrap(note, 120)
        fig.text(0.01, 0.01, text, fontsize=7, color="0.3", va="bottom", ha="left")
        rect = (0, 0.04 + 0.025 * text.count("\n"), 1, 1)
    return _save(fig, path, plt, rect, right_in=0.7)    # the "ideal actuator" label right of the axes


#: Figure kinds by name, for :func:`draw`.
FIGURE_KINDS = {
    "frequency_response": frequency_response_figure,
    "time_history": time_history_figure,
    "sweep": sweep_figure,
}


def draw(kind: str, path, **data):
    """Draw a figure of ``kind`` ('frequency_response', 'time_history', 'sweep') to ``path``.

    Raises
    ------
    ParameterError
        For an unknown kind (the message lists the known ones) or bad data.
    """
    if kind not in FIGURE_KINDS:
        raise ParameterError(f"unknown figure kind {kind!r}: kinds are {', '.join(FIGURE_KINDS)}")
    try:
        return FIGURE_KINDS[kind](path=path, **data)
    except TypeError as exc:   # a missing or unknown keyword
        raise ParameterError(f"figure kind {kind!r}: {exc}") from None


def _fr(vehicle, family):
    return {"kind": "frequency_response", "vehicle": vehicle, "family": family}


def _th(vehicles, motion, road):
    return {"kind": "time_history", "vehicles": vehicles, "motion": motion, "road": road}


#: Every figure the thesis lists, by number: what it shows. Frequency-response figures of the
#: chapter 5 actuator vehicles name the actuator (first order ``tau_h`` s, second order ``omega_n`` Hz).
THESIS_FIGURES = {
    "3.3": _fr(1, "bounce"), "3.4": _fr(2, "bounce"), "3.5": _fr(1, "pitch"), "3.6": _fr(2, "pitch"),
    "3.7": _fr(1, "roll"), "3.8": _fr(2, "roll"),
    "3.9": {"kind": "road", "road": "bump"}, "3.10": {"kind": "road", "road": "step"},
    "3.11": _th((1, 2), "bounce", "bump"), "3.12": _th((1, 2), "pitch", "bump"),
    "3.13": _th((1, 2), "roll", "bump"), "3.14": _th((1, 2), "bounce", "step"),
    "3.15": _th((1, 2), "pitch", "step"),
    "4.1": _fr(3, "bounce"), "4.2": _fr(3, "pitch"), "4.3": _fr(3, "roll"),
    "4.4": _th((1, 2, 3), "bounce", "bump"), "4.5": _th((1, 2, 3), "pitch", "bump"),
    "4.6": _th((1, 2, 3), "roll", "bump"), "4.7": _th((1, 2, 3), "bounce", "step"),
    "4.8": _th((1, 2, 3), "pitch", "step"),
    "4.10": _fr(4, "bounce"), "4.11": _fr(4, "pitch"), "4.12": _fr(4, "roll"),
    "4.13": _th((1, 2, 4), "bounce", "bump"), "4.14": _th((1, 2, 4), "pitch", "bump"),
    "4.15": _th((1, 2, 4), "roll", "bump"), "4.16": _th((1, 2, 4), "bounce", "step"),
    "4.17": _th((1, 2, 4), "pitch", "step"),
    "5.2": {**_fr(4, "bounce"), "actuator": ("first", 1.0)},
    "5.3": {**_fr(4, "bounce"), "actuator": ("first", 0.1)},
    "5.4": {**_fr(4, "bounce"), "actuator": ("first", 0.01)},
    "5.5": {"kind": "sweep", "actuator": "first", "quantities": "peaks"},
    "5.6": {"kind": "sweep", "actuator": "first", "quantities": "costs"},
    "5.7": {**_fr(4, "bounce"), "actuator": ("second", 0.5)},
    "5.8": {**_fr(4, "bounce"), "actuator": ("second", 2.0)},
    "5.9": {**_fr(4, "bounce"), "actuator": ("second", 10.0)},
    "5.10": {"kind": "sweep", "actuator": "second", "quantities": "peaks"},
    "5.11": {"kind": "sweep", "actuator": "second", "quantities": "costs"},
    "6.2": _th((1, 2, 5), "bounce", "bump"), "6.3": _th((1, 2, 5), "pitch", "bump"),
    "6.4": _th((1, 2, 5), "roll", "bump"), "6.5": _th((1, 5), "bounce", "step"),
    "6.6": _th((1, 5), "pitch", "step"),
    "6.7": _th((1, 6, 7), "bounce", "bump"), "6.8": _th((1, 6, 7), "pitch", "bump"),
    "6.9": _th((1, 6, 7), "roll", "bump"), "6.10": _th((1, 6, 7), "bounce", "step"),
    "6.11": _th((1, 6, 7), "pitch", "step"),
    "6.12": _th((1, 2, 8), "bounce", "bump"), "6.13": _th((1, 2, 8), "pitch", "bump"),
    "6.14": _th((1, 2, 8), "roll", "bump"), "6.15": _th((1, 2, 8), "bounce", "step"),
    "6.16": _th((1, 2, 8), "pitch", "step"),
}

_FAMILY_LABEL = {"bounce": ("bounce", "front and rear"), "pitch": ("pitch", "front and rear"),
                 "roll": ("roll", "left and right")}


def thesis_figure(number: str, path, *, frequencies=None, phases_deg=None, loop=None):
    """Draw the frequency-response figure ``number`` ('3.3' ... '4.12') of a linear vehicle 1-4.

    The responses are computed by :func:`thesis_figure_data`, drawn by :func:`frequency_response_figure`.

    The loop of the vehicle is built with :mod:`modelgen.thesis.vehicles` unless
    ``loop`` (a :class:`~modelgen.linear.system.LinearSystem`) is given, e.g. a
    vehicle with actuator dynamics for Figures 5.2-5.9. Time-history and
    sweep figures need simulations: draw them with :func:`time_history_figure`
    and :func:`thesis_sweep_figure`.

    Raises
    ------
    ParameterError
        For a number the thesis does not list, or a figure that is not a
        frequency response (the message says which function draws it).
    """
    return frequency_response_figure(path=path, **thesis_figure_data(number, frequencies=frequencies,
                                                                     phases_deg=phases_deg, loop=loop))


def thesis_figure_data(number: str, *, frequencies=None, phases_deg=None, loop=None) -> dict:
    """The responses and labels of frequency-response figure ``number``: the keywords of
    :func:`frequency_response_figure` but ``path`` (so that the figure can be drawn elsewhere, in a worker).

    The arguments and errors are those of :func:`thesis_figure`.
    """
    key = str(number).strip()
    if key not in THESIS_FIGURES:
        raise ParameterError(f"unknown figure {number!r}: the thesis lists {', '.join(THESIS_FIGURES)}")
    spec = THESIS_FIGURES[key]
    if spec["kind"] != "frequency_response":
        raise ParameterError(f"figure {key} is a {spec['kind'].replace('_', ' ')} figure: draw it with "
                             f"{'time_history_figure' if spec['kind'] == 'time_history' else 'thesis_sweep_figure'} "
                             "from simulated data")
    if loop is None:
        if "actuator" in spec:
            raise ParameterError(f"figure {key} needs the vehicle with actuator dynamics: pass its `loop`")
        loop = vehicle(spec["vehicle"]).loop(outputs=fr.BODY_OUTPUTS)
    family = spec["family"]
    res = fr.phase_family(loop, family, fr.DEFAULT_PHASES_DEG if phases_deg is None else phases_deg, frequencies)
    motion, wheels = _FAMILY_LABEL[family]
    act = ""
    if "actuator" in spec:
        order, value = spec["actuator"]
        act = f", {order} order actuator " + (f"τ_h = {value:g} s" if order == "first" else f"ω_n = {value:g} Hz")
    title = f"Figure {key}: {motion} response, varying phase between {wheels} tyres (vehicle {spec['vehicle']}{act})"
    lagging = "rear" if family != "roll" else "right"
    return {"frequencies": res.frequencies, "curves": dict(zip(res.labels, res.magnitude)), "title": title,
            "ylabel": f"|H'| {motion} per road height ({res.unit})", "legend_title": f"{lagging} tyres lag"}


def thesis_sweep_figure(number: str, path, result=None, **sweep_options):
    """Draw Figure 5.5, 5.6, 5.10 or 5.11 from ``result`` (run with ``sweep_options`` when not given); returns the path.

    Parameters
    ----------
    number : str
        One of :data:`modelgen.thesis.sweeps.SWEEP_FIGURES`.
    path : str or Path
        The PNG to write.
    result : modelgen.thesis.sweeps.SweepResult, optional
        The figure's sweep; :func:`modelgen.thesis.sweeps.run_sweep` is run with ``sweep_options`` when missing.

    Raises
    ------
    ParameterError
        For another figure number, or a result of the other sweep.
    """
    return sweep_figure(path=path, **thesis_sweep_data(number, result, **sweep_options))


def thesis_sweep_data(number: str, result=None, **sweep_options) -> dict:
    """The curves and labels of sweep figure ``number``: the keywords of :func:`sweep_figure` but ``path``.

    The arguments and errors are those of :func:`thesis_sweep_figure`.
    """
    key = str(number).strip()
    if key not in sweeps.SWEEP_FIGURES:
        raise ParameterError(f"figure {number!r} is not a sweep figure: sweep figures are "
                             f"{', '.join(sweeps.SWEEP_FIGURES)}")
    kind, quantities = sweeps.SWEEP_FIGURES[key]
    if result is None:
        result = sweeps.run_sweep(kind, **sweep_options)
    elif not isinstance(result, sweeps.SweepResult) or result.kind != kind:
        raise ParameterError(f"figure {key} needs the {kind!r} sweep (got {getattr(result, 'kind', result)!r})")
    what = "roll, pitch and bounce peaks" if quantities == sweeps.PEAK_QUANTITIES else "cost integrals"
    order = "first" if kind == "tau" else "second"
    title = (f"Figure {key}: % of the ideal actuator's improvement in the {what}\n"
             f"vs {order} order actuator {'time constant' if kind == 'tau' else 'natural frequency'}, "
             f"vehicle 4 on the slanted bump")
    series = {q if q != "total" else "J1+J2+J3+J4": result.percent[q] for q in quantities}
    return {"x": result.values, "series": series, "xlabel": sweeps.SWEEPS[kind]["label"],
            "ylabel": "% of the ideal actuator's improvement", "title": title, "logx": True,
            "note": above_ideal_note(series)}


#: A curve counts as above the ideal actuator's improvement beyond this many points (the total reaches
#: about 101% with the fastest actuators).
ABOVE_IDEAL_POINTS = 2.0


def above_ideal_note(series: dict) -> str:
    """What a curve above 100% of the ideal improvement means, naming the curves that go there ("" if none).

    ``series`` maps a quantity to its percentages over a sweep.
    """
    above = {q: float(np.nanmax(y)) for q, y in series.items() if np.nanmax(y) > 100.0 + ABOVE_IDEAL_POINTS}
    if not above:
        return ""
    below = [q for q in series if q not in above and q != "J1+J2+J3+J4"]
    names = ", ".join(f"{q} (up to {v:.0f}%)" for q, v in above.items())
    return (f"Above 100%: {names} improve more than with the ideal actuator. The lagging actuator delivers a "
            f"smoother, smaller force (J4 weighs the forces); vehicle 4's law minimises the weighted sum for the "
            f"design's random disturbance, not each integral on this one road, so the lag can move one integral "
            f"past the ideal while " + (", ".join(below) if below else "the others") + " fall short.")


def draw_sweep_figures(directory, results: dict | None = None, **sweep_options) -> dict:
    """Draw Figures 5.5, 5.6, 5.10 and 5.11 into ``directory`` (``figure_5_5.png`` ...); returns ``{number: path}``.

    ``results`` maps ``'tau'``/``'omega'`` to :class:`~modelgen.thesis.sweeps.SweepResult` (run when missing).

    Raises
    ------
    ParameterError
        If ``directory`` does not exist.
    """
    folder = Path(directory)
    if not folder.is_dir():
        raise ParameterError(f"`directory` does not exist: {str(folder)!r}")
    results = dict(results or {})
    out = {}
    for number, (kind, _) in sweeps.SWEEP_FIGURES.items():
        if kind not in results:
            results[kind] = sweeps.run_sweep(kind, **sweep_options)
        out[number] = thesis_sweep_figure(number, folder / f"figure_{number.replace('.', '_')}.png", results[kind])
    return out
