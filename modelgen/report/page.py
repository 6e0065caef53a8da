"""The report's page: the blocks a section is made of, and their layout by the jinja2 templates in ``templates/``."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import jinja2
import numpy as np

__all__ = [
    "Text",
    "Bullets",
    "Table",
    "Figure",
    "Section",
    "SectionBuilder",
    "DEFAULT_LEGEND",
    "format_cell",
    "format_fixed",
    "markdown_cell",
    "slug",
    "environment",
    "render_page",
]


@dataclass(frozen=True)
class Text:
    """A paragraph or a heading of plain text (``kind`` 'paragraph' or 'heading'), escaped by the HTML template."""

    kind: str
    text: str


@dataclass(frozen=True)
class Bullets:
    """A bulleted list of plain-text items."""

    items: tuple
    kind: str = field(default="bullets", init=False)


#: What a shaded (highlighted) row means unless a table says otherwise.
DEFAULT_LEGEND = "outside the tolerance"


@dataclass(frozen=True)
class Table:
    """A table: header labels, rows of raw values, a highlight flag per row, a caption and a legend.

    The templates format each value with :func:`format_cell`; ``flags[i]`` true marks row ``i``
    (shaded), and ``legend`` says what a shaded row means (shown under the table when a row is shaded).
    """

    header: tuple
    rows: tuple
    flags: tuple
    caption: str = ""
    legend: str = DEFAULT_LEGEND
    kind: str = field(default="table", init=False)

    @property
    def shaded(self) -> bool:
        """Whether any row is shaded (then the legend is shown)."""
        return any(self.flags)


@dataclass(frozen=True)
class Figure:
    """A figure: its path relative to the report's folder and its caption."""

    src: str
    caption: str
    kind: str = field(default="figure", init=False)


@dataclass(frozen=True)
class Section:
    """One part of the report: its title and its blocks, in order."""

    title: str
    blocks: tuple = ()

    @property
    def figures(self) -> list:
        """The sources of the section's figures, relative to the report's folder."""
        return [b.src for b in self.blocks if isinstance(b, Figure)]


class SectionBuilder:
    """Collects the blocks of one section in order; :meth:`done` returns the :class:`Section`."""

    def __init__(self, title: str):
        self.title = title
        self._blocks = []

    def para(self, text: str):
        self._blocks.append(Text("paragraph", str(text)))

    def bullets(self, items):
        self._blocks.append(Bullets(tuple(str(i) for i in items)))

    def heading(self, text: str):
        self._blocks.append(Text("heading", str(text)))

    def table(self, header, rows, flags=None, caption: str = "", legend: str = DEFAULT_LEGEND):
        """``flags[i]`` true marks row ``i`` (shaded); ``legend`` says what shading means in this table."""
        rows = tuple(tuple(r) for r in rows)
        flags = tuple(bool(f) for f in flags) if flags is not None else (False,) * len(rows)
        self._blocks.append(Table(tuple(header), rows, flags, caption, legend))

    def figure(self, path, caption: str):
        self._blocks.append(Figure(f"figures/{Path(path).name}", caption))

    def done(self) -> Section:
        return Section(self.title, tuple(self._blocks))


def format_fixed(value: float, digits: int = 4) -> str:
    """``value`` in fixed notation with at least ``digits`` significant digits (none dropped left of the point).

    One style for every number of the report: ``10790`` and ``-6072``, ``0.1187``, ``12.35``, never
    ``1.079e+04``. Only magnitudes below 1e-4 (residuals, tiny gains) are written with an exponent,
    ``2.3e-07``, where fixed notation would be a run of zeros; zero is ``0``.
    """
    value = float(value)
    if value == 0.0:
        return "0"
    magnitude = abs(value)
    if magnitude < 1e-4:
        return f"{value:.{digits - 1}e}"
    decimals = max(0, digits - 1 - int(np.floor(np.log10(magnitude))))
    text = f"{value:.{decimals}f}"
    return "0" if float(text) == 0.0 else text


def format_cell(value) -> str:
    """A table cell as text: ``-`` for a missing or non-finite number, numbers by :func:`format_fixed`.

    Booleans are words (``yes``/``no``), never Python's ``True``; text is kept as it is (a thesis value
    is passed as its printed string).
    """
    if value is None:
        return "-"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return "-"
        return format_fixed(value)
    return str(value)


def slug(text: str) -> str:
    """The anchor a Markdown renderer (GitHub's) gives a heading: lower case, punctuation dropped, spaces to ``-``."""
    kept = "".join(ch for ch in str(text).lower() if ch.isalnum() or ch in " -_")
    return kept.replace(" ", "-")


def markdown_cell(text) -> str:
    """Text for a Markdown table cell: ``|`` escaped, line breaks as spaces."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def environment() -> jinja2.Environment:
    """The templates' environment: autoescaped HTML, strict about undefined names.

    Filters: ``cell`` (:func:`format_cell`) for table cells, ``md`` (:func:`markdown_cell`) for the cells
    of a Markdown table, ``slug`` (:func:`slug`) for the Markdown copy's links to its headings.
    """
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("modelgen.report", "templates"),
        autoescape=jinja2.select_autoescape(enabled_extensions=("html.j2",), disabled_extensions=("md.j2",),
                                            default=True),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["cell"] = format_cell
    env.filters["md"] = markdown_cell
    env.filters["slug"] = slug
    return env


def render_page(template: str, *, sections, timings, version: str, elapsed: float | None = None) -> str:
    """Render ``template`` ("report.html.j2" or "report.md.j2") for the sections and the stage times ``(name, s)``.

    ``elapsed`` is the whole run's time (s), when stages ran beside each other; the sum of ``timings`` otherwise.
    """
    timings = list(timings)
    total = sum(t for _, t in timings) if elapsed is None else float(elapsed)
    return environment().get_template(template).render(
        sections=list(sections), timings=timings, total=total, version=version, beside=elapsed is not None)
