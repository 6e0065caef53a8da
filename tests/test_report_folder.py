"""The report's folder: its manifest, never deleting what it did not write, one line for file system errors, signals."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from modelgen import cli
from modelgen.errors import ParameterError
from modelgen.report import document, folder
from modelgen.report.folder import MARKER

CLI = [sys.executable, "-m", "modelgen"]


def _stage_writing(path, text="a user's notes"):
    """A report stage that, while the study runs, writes ``path`` as someone else would."""
    def stage(ctx):
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(text)
        return []
    return stage


def _figure_stage(ctx):
    """A stage that draws into the figures folder, as the real ones do."""
    ctx.figure_path("9.9").write_bytes(b"\x89PNG not really" * 100)
    return []


def _snapshot(root):
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(Path(root).rglob("*")) if p.is_file()}


def _report(out, stages=()):
    return document.build_report(out, stages=list(stages), progress=False)


def test_the_manifest_lists_every_file_with_its_sha256(tmp_path):
    summary = _report(tmp_path / "r", [("fig", _figure_stage)])
    data = json.loads((tmp_path / "r" / MARKER).read_text())
    on_disk = {p.relative_to(tmp_path / "r").as_posix(): p for p in (tmp_path / "r").rglob("*")
               if p.is_file() and p.name != MARKER}
    assert set(data["files"]) == set(on_disk) == {"index.html", "report.md", "figures/fig_9_9.png"}
    for rel, path in on_disk.items():
        assert data["files"][rel] == {"sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                                      "bytes": path.stat().st_size}
    assert data["folders"] == ["figures"]
    assert summary.files == data["files"] and summary.replaced is None
    assert folder.audit(tmp_path / "r") is None


def test_an_unchanged_report_is_replaced_and_its_files_go(tmp_path):
    _report(tmp_path / "r", [("fig", _figure_stage)])
    summary = _report(tmp_path / "r")
    assert summary.replaced == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]            # nothing left beside it
    assert not (tmp_path / "r" / "figures" / "fig_9_9.png").exists()
    assert summary.as_dict()["checks"] == {"out_was": "a report", "previous_files_verified": 3}


def test_a_report_whose_own_file_was_deleted_is_replaced(tmp_path):
    _report(tmp_path / "r", [("fig", _figure_stage)])
    (tmp_path / "r" / "report.md").unlink()
    assert _report(tmp_path / "r").replaced == 3
    assert (tmp_path / "r" / "report.md").is_file()


@pytest.mark.parametrize("what, expected", [
    ("added file", r"holds 1 file\(s\) the report did not write \(figures/mine\.png\)"),
    ("added folder", r"holds 1 file\(s\) the report did not write \(drafts/\)"),
    ("link", r"holds 1 file\(s\) the report did not write \(link\)"),
    ("edited", r"holds 1 report file\(s\) changed since the report wrote them \(index\.html\)"),
    ("same size", r"changed since the report wrote them \(report\.md\)"),
    ("old marker", r"without a valid manifest"),
    ("no marker", r"exists and is not a modelgen report"),
])
def test_refuses_at_the_start_a_report_holding_what_it_did_not_write(tmp_path, what, expected):
    out = tmp_path / "r"
    _report(out)
    if what == "added file":
        (out / "figures" / "mine.png").write_bytes(b"precious")
    elif what == "added folder":
        (out / "drafts").mkdir()
    elif what == "link":
        (out / "link").symlink_to(tmp_path)
    elif what == "edited":
        (out / "index.html").write_text("my edits")
    elif what == "same size":
        text = (out / "report.md").read_text()
        (out / "report.md").write_text(text[::-1])
    elif what == "old marker":
        (out / MARKER).write_text("modelgen reproduction report\n")
    elif what == "no marker":
        (out / MARKER).unlink()
    before = _snapshot(out)
    with pytest.raises(ParameterError, match=expected):
        document.build_report(out, stages=[("boom", pytest.fail)], progress=False)   # refused before any stage
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_a_folder_created_at_out_during_the_run_is_kept(tmp_path):
    out = tmp_path / "r"
    with pytest.raises(ParameterError, match=r"r exists and is not a modelgen report: left it as it was; "
                                             r"the new report is in .*/r\.new$"):
        _report(out, [("someone else", _stage_writing(out / "notes.txt"))])
    assert _snapshot(out) == {"notes.txt": b"a user's notes"}
    assert (tmp_path / "r.new" / "index.html").is_file() and folder.audit(tmp_path / "r.new") is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r", "r.new"]   # no .partial-* left


def test_a_file_added_to_a_report_during_the_run_is_kept_and_so_is_the_report(tmp_path):
    out = tmp_path / "r"
    _report(out, [("fig", _figure_stage)])
    (tmp_path / "r.new").mkdir()                                        # taken: the next free name is used
    (tmp_path / "r.new" / "x").write_text("x")
    before = _snapshot(out)
    with pytest.raises(ParameterError, match=r"\(figures/late\.txt\): left it as it was; the new report is in "
                                             r".*/r\.new-2$"):
        _report(out, [("someone else", _stage_writing(out / "figures" / "late.txt", "late"))])
    assert _snapshot(out) == {**before, "figures/late.txt": b"late"}
    assert (tmp_path / "r.new-2" / "index.html").is_file()
    assert _snapshot(tmp_path / "r.new") == {"x": b"x"}


def test_a_file_put_at_out_during_the_run_is_kept(tmp_path):
    out = tmp_path / "r"
    with pytest.raises(ParameterError, match=r"exists and is not a folder: left it as it was"):
        _report(out, [("someone else", _stage_writing(out, "a file in the way"))])
    assert out.read_text() == "a file in the way"
    assert (tmp_path / "r.new" / "index.html").is_file()


def test_an_empty_folder_created_at_out_during_the_run_is_replaced(tmp_path):
    out = tmp_path / "r"

    def mkdir(ctx):
        out.mkdir()
        return []
    assert _report(out, [("mkdir", mkdir)]).replaced == 0
    assert (out / "index.html").is_file() and sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_a_file_added_in_the_instant_before_the_move_is_seen_and_kept(tmp_path, monkeypatch):
    """The second look, after the target is moved aside, sees what the first one could not."""
    out = tmp_path / "r"
    _report(out)
    before = _snapshot(out)
    real_rename = os.rename

    def rename(src, dst):
        real_rename(src, dst)
        if Path(src) == out and ".old-" in Path(dst).name:
            (Path(dst) / "late.txt").write_text("late")                # a writer with its cwd inside
    monkeypatch.setattr(folder.os, "rename", rename)
    with pytest.raises(ParameterError, match=r"\(late\.txt\): left it as it was; the new report is in"):
        _report(out)
    assert _snapshot(out) == {**before, "late.txt": b"late"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r", "r.new"]


def test_a_file_added_after_the_last_look_is_never_deleted(tmp_path, monkeypatch, capsys):
    """The previous report is removed file by file, by its manifest: anything else stays, and is said where."""
    out = tmp_path / "r"
    _report(out)
    real_rename = os.rename
    aside = []

    def rename(src, dst):
        real_rename(src, dst)
        if Path(src) == out:
            aside.append(Path(dst))
        elif Path(dst) == out and aside:
            (aside[0] / "figures" / "late.png").write_text("late")       # after the second look
    monkeypatch.setattr(folder.os, "rename", rename)
    _report(out)
    assert _snapshot(tmp_path / "r.kept") == {"figures/late.png": b"late"}
    assert "kept in" in capsys.readouterr().err
    assert folder.audit(out) is None


def test_ctrl_c_is_held_while_the_folders_move():
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with folder._signals_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
            reached.append(True)
    assert reached == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_unreadable_stage_output_folder_is_one_line(tmp_path):
    def unwritable(ctx):
        ctx.figures_dir.rmdir()
        ctx.figures_dir.write_text("not a folder")
        (ctx.figures_dir / "x.png").write_bytes(b"")                      # NotADirectoryError, inside the report
    with pytest.raises(ParameterError, match=r"^--out .*/r: cannot write the report: Not a directory"):
        _report(tmp_path / "r", [("bad", unwritable)])
    assert list(tmp_path.iterdir()) == []


def _run(*args, **kw):
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=300, **kw)


@pytest.mark.parametrize("where", ["/proc/x", "/sys/x", "/proc/self/x", "FILE", "FILE/x", "NOPE/x", "NOTREPORT"])
def test_file_system_errors_are_one_line_and_exit_2(tmp_path, capsys, where):
    (tmp_path / "FILE").write_text("x")
    (tmp_path / "NOTREPORT").mkdir()
    (tmp_path / "NOTREPORT" / "thesis.tex").write_text("mine")
    out = where if where.startswith("/") else str(tmp_path / where)
    assert cli.main(["reproduce", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.startswith("python -m modelgen reproduce: error: --out ") and len(err.splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FILE", "NOTREPORT"]
    assert (tmp_path / "NOTREPORT" / "thesis.tex").read_text() == "mine"


def test_proc_and_sys_end_in_one_line_in_a_fresh_process():
    for out in ("/proc/x", "/sys/x"):
        proc = _run("reproduce", "--out", out)
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.startswith(f"python -m modelgen reproduce: error: --out {out}: cannot create a folder in ")
        assert len(proc.stderr.splitlines()) == 1, proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("sig, status, word", [(signal.SIGTERM, 143, "terminated"),
                                               (signal.SIGINT, 130, "interrupted")])
def test_a_signal_mid_run_leaves_no_partial_folder_and_the_old_report(tmp_path, sig, status, word):
    out = tmp_path / "report"
    _report(out, [("fig", _figure_stage)])
    before = _snapshot(out)
    proc = subprocess.Popen([*CLI, "reproduce", "--out", str(out), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while not any(".partial-" in p.name for p in tmp_path.iterdir()):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the run never started its report"
            time.sleep(0.05)
        time.sleep(1.0)                                                    # inside a stage
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == status, stderr
    assert stderr.splitlines()[-1] == f"python -m modelgen reproduce: {word}", stderr
    assert "Traceback" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
    assert _snapshot(out) == before
