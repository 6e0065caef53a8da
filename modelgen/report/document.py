"""The reproduction report: every check, table and figure of the study in one self-contained HTML page (and Markdown).

The stages (:mod:`modelgen.report.sections`) compute each section's data; the
page is laid out by the jinja2 templates of ``templates/``
(:mod:`modelgen.report.page`); this module runs the stages and writes the
report atomically.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path

from ..errors import ParameterError
from ..thesis.derivations import use_cached_matrices
from ..thesis.vehicles import check_gain_source
from .folder import MARKER, check_output_folder, filesystem_error, replace, write_manifest
from .workers import WORKERS, Workers
from .page import Section, render_page
from .sections import APART, GAIN_SOURCE_STAGE, STAGES, Context

__all__ = ["Section", "build_report", "ReportSummary", "STAGES", "MARKER"]


@dataclass(frozen=True)
class ReportSummary:
    """What :func:`build_report` wrote: the page, every file with its sha256, the time of each stage.

    ``replaced`` is the number of files of the previous report at ``folder``
    that were checked against its manifest and replaced (0 for an empty
    folder), None if ``folder`` did not exist. The figures are drawn and
    the stages of :data:`~modelgen.report.sections.APART` run in
    ``workers`` worker processes beside the other stages: ``stages`` holds
    each stage's own time (its computing, not the drawing of its figures),
    ``figures_wait`` the seconds waited after the last stage for what the
    workers had still to do, ``seconds`` the whole run's; ``figures_drawn``
    figures were drawn and ``figures_reused`` copied from the figure cache.
    """

    folder: Path
    files: dict
    stages: tuple
    gains: str | None
    replaced: int | None
    figures_wait: float = 0.0
    workers: int = 0
    seconds: float = 0.0
    figures_drawn: int = 0
    figures_reused: int = 0

    @property
    def index(self) -> Path:
        """The HTML page."""
        return self.folder / "index.html"

    @property
    def markdown(self) -> Path:
        """The Markdown copy."""
        return self.folder / "report.md"

    def as_dict(self) -> dict:
        """The summary as JSON-ready data (``reproduce --format json``)."""
        return {"index": str(self.index), "markdown": str(self.markdown), "folder": str(self.folder),
                "manifest": str(self.folder / MARKER), "gains": self.gains,
                "stages": [{"name": n, "seconds": s} for n, s in self.stages],
                "workers": {"processes": self.workers, "wait_seconds": self.figures_wait},
                "figures": {"drawn": self.figures_drawn, "reused_from_cache": self.figures_reused},
                "seconds": self.seconds,
                "files": [{"path": p, **e} for p, e in sorted(self.files.items())],
                "checks": {"out_was": "absent" if self.replaced is None else "empty" if not self.replaced
                           else "a report", "previous_files_verified": self.replaced or 0}}


def build_report(out, *, gains: str | None = None, stages=None, progress: bool = True,
                 workers: int = WORKERS, figure_cache: bool = True) -> ReportSummary:
    """Run the whole study and write the report into ``out``; returns what was written.

    The figures are drawn, and the stages of
    :data:`~modelgen.report.sections.APART` run, by ``workers`` worker
    processes (0: by this process, in turn) while the other stages go on;
    those stages are handed over as soon as the gain source is chosen, so
    they start before the figures. The sections are in the order of
    ``stages`` whatever ran where. With ``figure_cache`` a figure whose kind
    and data were drawn before by the same code and settings is copied from
    the figure cache (:mod:`modelgen.report.figcache`) instead of drawn.

    The report is built in a temporary folder beside ``out`` and moved into
    place only when every stage has succeeded, so a failed or interrupted run
    leaves no half-written report (and an earlier report stays as it was).
    ``out`` must not exist, or be empty, or be a report this function wrote
    and nobody changed: the rules are those of :mod:`modelgen.report.folder`,
    checked at the start and again when the report replaces ``out``.

    Raises
    ------
    ParameterError
        If ``out`` is refused, at the start or at the end (then the new
        report is kept beside it, and the message says where), or cannot be
        written (the message is the file system's reason, on one line).
    """
    out = check_output_folder(out)
    if gains is not None:
        check_gain_source(gains)
    stages = STAGES if stages is None else stages
    try:
        work = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
        work.chmod(0o755)  # mkdtemp makes it private; a report is for reading
    except OSError as exc:
        raise ParameterError(f"--out {out}: cannot create a folder in {out.parent}: {exc.strerror or exc}") from None
    began = time.perf_counter()
    pool = Workers(workers, figure_cache)
    try:
        ctx = Context(work / "figures", gains, pool)
        use_cached_matrices()   # the model's linearised matrices from the derivation cache, before a stage needs them
        sections, timings = [], []
        try:
            ctx.figures_dir.mkdir()
            bar = _progress(stages, progress)
            done, handed = [], {}

            def hand_over(first):
                # the stages of APART from ``first`` on, to the workers: they read only the gain source
                for k, (_, f) in enumerate(stages[first:], first):
                    if f in APART and k not in handed:
                        handed[k] = pool.stage(f, ctx)

            for index, (name, func) in enumerate(bar):
                if hasattr(bar, "set_description"):
                    bar.set_description(name)
                if pool.workers and func in APART:
                    hand_over(index)
                    done.append((name, handed[index], True))
                    continue
                start = time.perf_counter()
                result = func(ctx)
                done.append((name, (result, time.perf_counter() - start), False))
                if pool.workers and func is GAIN_SOURCE_STAGE:
                    hand_over(index + 1)       # the gain source is known: they start now, ahead of the figures
            wait = pool.finish()
            shown = []
            for name, result, apart in done:
                result, seconds = result.result() if apart else result
                sections += result
                timings.append((name, seconds))
                shown.append((f"{name} (in a worker process)" if apart else name, seconds))
            if pool.workers and (pool.drawn or any(apart for *_, apart in done)):
                reused = f", {pool.reused} reused from the figure cache" if pool.reused else ""
                shown.append((f"the wait after the last stage for the {workers} worker processes "
                              f"({pool.drawn} figures drawn there{reused})", wait))
            _write(work, sections, shown, time.perf_counter() - began)
            files = write_manifest(work)
            replaced = replace(work, out)
        except OSError as exc:
            if not _within(exc, work, out):
                raise
            raise filesystem_error(out, exc) from None
    except BaseException:
        pool.close()                                # before the folder goes: no worker writes into it after
        shutil.rmtree(work, ignore_errors=True)    # gone already if it was moved into place or kept
        raise
    pool.close()
    return ReportSummary(out, files, tuple(timings), ctx.gains, replaced, wait, pool.workers,
                         time.perf_counter() - began, pool.drawn, pool.reused)


def _within(exc: OSError, work: Path, out: Path) -> bool:
    """Whether ``exc`` is about the report's own folders (not, say, the build cache)."""
    for name in (exc.filename, exc.filename2):
        if isinstance(name, (str, Path)):
            path = Path(name).absolute()
            if path == out or out in path.parents or work in path.parents or path == work:
                return True
            if path.parent == out.parent and path.name.startswith((f".{out.name}.", f"{out.name}.")):
                return True
    return False


def _progress(stages, enabled):
    """The stages, wrapped in a progress bar on stderr if ``enabled`` and stderr is a terminal."""
    stream = sys.stderr
    if not enabled or stream is None or not stream.isatty():
        return stages
    from tqdm import tqdm

    class _Bar(tqdm):
        monitor_interval = 0     # no monitor thread: with no other thread the report's workers are forked

    return _Bar(stages, unit="stage", file=stream, leave=True)


def _write(folder: Path, sections, timings, elapsed: float):
    """Write ``index.html`` and ``report.md`` of ``sections`` with the time of each stage and of the whole run."""
    for template, name in (("report.html.j2", "index.html"), ("report.md.j2", "report.md")):
        page = render_page(template, sections=sections, timings=timings, version=version("modelgen"),
                           elapsed=elapsed)
        (folder / name).write_text(page, encoding="utf-8")
