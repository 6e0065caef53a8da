"""The derived matrices against Appendix C: equal everywhere but at the named errata, each with its evidence."""

import json
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp

from modelgen.thesis import transcription as thesis
from modelgen.thesis.crosscheck import MISPRINT, crosscheck, observer_gain, stated_frequencies
from modelgen.symbolic.modes import vehicle_modes
from modelgen.symbolic.vehicle7dof import vehicle7dof

# Every printed entry that differs from the derived one: (matrix, row, col) -> (verdict, the evidence it needs).
# "frequencies": the printed entry moves a stated natural frequency away from the thesis's value;
# "K_e": the printed entry would break the reproduction of Appendix B's K_e;
# "mirror": the printed entry breaks left/right symmetry that its mirror-image entry obeys;
# "mass": the printed entry divides by another wheel's mass than the rest of its equation;
# "rows": the printed matrix has a row too many; "definition": it contradicts eqs 3.13-3.19.
ERRATA = {
    ("A_tilde", 2, 2): (MISPRINT, {"K_e"}),                      # factor 2 missing in the pitch damping
    ("A_tilde", 2, 4): (MISPRINT, {"K_e", "frequencies"}),       # factor 2 missing in the pitch stiffness
    ("A_tilde", 12, 12): (MISPRINT, {"K_e", "mirror"}),          # wheel 3 damping left out
    ("A_tilde", 14, 13): (MISPRINT, {"K_e", "mirror", "frequencies"}),  # wheel 4 stiffness left out
    ("A_tilde", 14, 14): (MISPRINT, {"K_e", "mirror", "frequencies"}),  # wheel 4 damping left out
    ("B1_tilde", 12, 3): (MISPRINT, {"mirror", "mass"}),         # -1/M_1 for -1/M_3 (same value at Appendix A)
    ("B1_tilde", 14, 4): (MISPRINT, {"mirror", "mass"}),         # -1/M_1 for -1/M_4
    ("B2_tilde", 15, None): (MISPRINT, {"rows"}),                # 19 rows printed for 18 states
    ("D", 5, 15): (MISPRINT, {"definition"}),                    # -1/4 where eq 3.15 gives -b/(2(a+b))
    ("D", 5, 16): (MISPRINT, {"definition"}),
    ("D", 5, 17): (MISPRINT, {"definition"}),
    ("D", 5, 18): (MISPRINT, {"definition"}),
}

EVIDENCE_WORDS = {
    "K_e": "K_e would differ from Appendix B",
    "frequencies": "natural frequencies become",
    "mirror": "breaks left/right symmetry",
    "mass": "where every other printed entry of row",
    "rows": "rows for the 18 states",
    "definition": "the printed matrix contradicts it",
}


@pytest.fixture(scope="module")
def result():
    return crosscheck()


def test_the_errata_are_exactly_these(result):
    found = {(d.matrix, d.row, d.col): d for d in result.differences}
    assert set(found) == set(ERRATA)
    for key, (verdict, kinds) in ERRATA.items():
        d = found[key]
        assert d.verdict == verdict, key
        text = " ".join(d.evidence)
        for kind in kinds:
            assert EVIDENCE_WORDS[kind] in text, (key, kind, text)


def test_every_printed_entry_was_compared(result):
    assert result.compared == {"A_tilde": 324, "B1_tilde": 72, "B2_tilde": 72, "D": 72, "C": 112}


def test_each_printed_block_equals_the_derived_one_elsewhere():
    """A direct entry-by-entry reading, independent of the cross-check's own bookkeeping."""
    mats = vehicle7dof().matrices()
    for name, printed in thesis.PRINTED.items():
        derived = sp.Matrix(mats[name].expr)[:, [c - 1 for c in printed.cols]]
        rows = list(range(printed.entries.rows))
        if name == "B2_tilde":
            rows.pop(14)  # the extra printed row (see ERRATA)
        for pi, di in zip(rows, range(derived.rows)):
            for pj in range(derived.cols):
                key = (name, printed.rows[pi], printed.cols[pj])
                if key in ERRATA:
                    continue
                assert sp.simplify(derived[di, pj] - printed.entries[pi, pj]) == 0, key


def test_observer_gain_reproduces_appendix_b(result):
    """K_e from the derived A_tilde and C equals Appendix B's to its printed digits (112 entries)."""
    v = vehicle7dof()
    K = observer_gain(v.tracking[0].numeric()[:14, :14], v.C.numeric())
    assert K.shape == thesis.K_E.shape == (14, 8)
    assert np.all(np.abs(K - thesis.K_E) <= np.maximum(0.0015, 5e-4 * np.abs(thesis.K_E)))
    assert result.observer["max_abs_deviation_from_appendix_B"] < 0.0015


def test_printed_entries_would_break_the_stated_frequencies():
    """Put each printed A_tilde erratum in the derived matrix: the stated frequencies no longer all match."""
    v = vehicle7dof()
    A = v.tracking[0].numeric()
    stated = stated_frequencies()
    printed = thesis.PRINTED["A_tilde"]

    def worst(M):
        modes = vehicle_modes(M)
        return max(min((abs(m.undamped_hz - f) for m in modes if m.name == name), default=np.inf)
                   for name, f in stated.items())

    assert worst(A) < 0.01
    for (i, j) in [(2, 4), (14, 13)]:
        M = A.copy()
        M[i - 1, j - 1] = float(printed.entry(i, j).xreplace(v.catalogue.defaults().symbol_values()))
        assert worst(M) > 0.01, (i, j)


def test_frequency_table(result):
    by_mode = {r["mode"]: r for r in result.frequencies}
    for name, row in by_mode.items():
        assert abs(row["derived_undamped_hz"] - row["stated_hz"]) < 0.01, name
    assert abs(by_mode["pitch"]["printed_undamped_hz"] - 0.91) > 0.1


def test_cli_json_records():
    proc = subprocess.run([sys.executable, "-m", "modelgen", "crosscheck", "--format", "json"],
                          capture_output=True, text=True, check=True)
    records = json.loads(proc.stdout)
    assert {(r["matrix"], r["row"], r["col"]) for r in records} == set(ERRATA)
    fields = {"matrix", "row", "col", "row_label", "col_label", "printed", "derived", "verdict", "evidence"}
    assert all(set(r) == fields for r in records)
    a22 = next(r for r in records if (r["matrix"], r["row"], r["col"]) == ("A_tilde", 2, 2))
    assert a22["row_label"] == "thd" and a22["col_label"] == "thd"


def test_cli_text_names_every_difference():
    proc = subprocess.run([sys.executable, "-m", "modelgen", "crosscheck"], capture_output=True, text=True, check=True)
    for matrix, row, col in ERRATA:
        assert f"{matrix}({row},{'-' if col is None else col})" in proc.stdout
    assert "undamped natural frequencies" in proc.stdout
