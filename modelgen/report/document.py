"""The reproduction report: every check, table and figure of the study in one self-contained HTML page (and Markdown).

The stages (:mod:`modelgen.report.sections`) compute each section's data; the
page is laid out by the jinja2 templates of ``templates/``
(:mod:`modelgen.report.page`); this module runs the stages and writes the
report atomically.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from importlib.metadata import version
from pathlib import Path

from ..errors import ParameterError
from ..thesis.vehicles import check_gain_source
from .page import Section, render_page
from .sections import STAGES, Context

__all__ = ["Section", "build_report", "STAGES", "MARKER"]

#: The file that marks a folder as a modelgen report (so that --out never replaces anything else).
MARKER = ".modelgen-report"


def _check_output_folder(out: Path) -> Path:
    out = Path(out).resolve()
    if out.exists() and not out.is_dir():
        raise ParameterError(f"--out {out} exists and is not a folder")
    if out.exists() and any(out.iterdir()) and not (out / MARKER).exists():
        raise ParameterError(f"--out {out} exists and is not a modelgen report: refusing to replace it")
    parent = out.parent
    if not parent.is_dir():
        raise ParameterError(f"--out {out}: its parent folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ParameterError(f"--out {out}: cannot write in {parent}")
    return out


def build_report(out, *, gains: str | None = None, stages=None, progress: bool = True) -> Path:
    """Run the whole study and write the report into ``out``; returns the path of ``index.html``.

    The report is built in a temporary folder beside ``out`` and moved into
    place only when every stage has succeeded, so a failed run leaves no
    half-written report (and an earlier report stays as it was).

    Raises
    ------
    ParameterError
        If ``out`` cannot be written or is a folder that is not a modelgen report.
    """
    out = _check_output_folder(out)
    if gains is not None:
        check_gain_source(gains)
    stages = STAGES if stages is None else stages
    work = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    work.chmod(0o755)  # mkdtemp makes it private; a report is for reading
    try:
        (work / "figures").mkdir()
        ctx = Context(work / "figures", gains)
        sections, timings = [], []
        bar = _progress(stages, progress)
        for name, func in bar:
            if hasattr(bar, "set_description"):
                bar.set_description(name)
            start = time.perf_counter()
            sections += func(ctx)
            timings.append((name, time.perf_counter() - start))
        _write(work, sections, timings)
        (work / MARKER).write_text("modelgen reproduction report\n")
        _replace(work, out)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return out / "index.html"


def _progress(stages, enabled):
    if not enabled:
        return stages
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return stages
    return tqdm(stages, unit="stage", file=sys.stderr, leave=True)


def _replace(work: Path, out: Path):
    old = None
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        out.rename(old)
    work.rename(out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _write(folder: Path, sections, timings):
    """Write ``index.html`` and ``report.md`` of ``sections`` with the time of each stage."""
    for template, name in (("report.html.j2", "index.html"), ("report.md.j2", "report.md")):
        page = render_page(template, sections=sections, timings=timings, version=version("modelgen"))
        (folder / name).write_text(page, encoding="utf-8")
