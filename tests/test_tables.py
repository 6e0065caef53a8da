"""Tables 3.1-4.4 and chapter 7 reproduced, the gain-source recommendation, and the two commands."""

import json

import numpy as np
import pytest

from modelgen.thesis import transcription as thesis
from modelgen.cli import main
from modelgen.commands.tables import RECOMMENDED_GAINS
from modelgen.thesis.ledgers import outside_tolerance
from modelgen.thesis.study import STUDY_TABLES, chapter7, response_reductions, table_records, tolerance

OUTSIDE_TOLERANCE = outside_tolerance("outside_tolerance_3_4")

# Chapter 7 as printed: "improves the sum of the cost integrals 75.5%", "by 76.0%", "by 62.6%".
CHAPTER_7 = {2: 75.5, 3: 76.0, 4: 62.6}


@pytest.fixture(scope="module")
def records():
    return table_records(gains=RECOMMENDED_GAINS)


def test_every_printed_entry_is_compared(records):
    assert len(records) == 6 * (5 + 5 + 5)
    assert all(r.thesis is not None for r in records)
    assert {r.table for r in records} == set(STUDY_TABLES)


def test_tolerance_rule():
    assert tolerance(928.98, 2) == pytest.approx(0.05 * 928.98)
    assert tolerance(0.0028, 4) == pytest.approx(0.0002)     # 2 units of the last digit beat 5%


def test_entries_outside_tolerance_are_exactly_the_listed_ones(records):
    outside = {r.key for r in records if not r.within}
    assert outside == set(OUTSIDE_TOLERANCE), (
        f"newly outside: {sorted(outside - set(OUTSIDE_TOLERANCE))}; "
        f"now inside: {sorted(set(OUTSIDE_TOLERANCE) - outside)}")
    assert all(reason for reason in OUTSIDE_TOLERANCE.values())


def test_vehicle_1_columns_are_within_tolerance(records):
    assert all(r.within for r in records if r.vehicle == 1)


@pytest.mark.parametrize("gains", ["thesis", "computed"])
def test_chapter_7_percentages_within_3_points(gains):
    for v, c in chapter7(gains).items():
        assert c["thesis"] == CHAPTER_7[v]
        assert abs(c["ours"] - CHAPTER_7[v]) <= 3.0, (gains, v, c)


def test_appendix_B_gains_reproduce_the_tables_better_than_the_computed_ones(records):
    computed = table_records(gains="computed")
    miss_thesis = sum(not r.within for r in records)
    miss_computed = sum(not r.within for r in computed)
    assert RECOMMENDED_GAINS == "thesis"
    assert miss_thesis * 3 < miss_computed


def test_stated_peak_reductions_of_roll_and_pitch_on_the_bump(records):
    """Roll and pitch peaks on the bump (the text's "peak roll/pitch reduced by ...%")."""
    got = {(r["vehicle"], r["motion"]): r for r in response_reductions(RECOMMENDED_GAINS)
           if r["road"] == "bump" and r["measure"] == "peak"}
    for v in (2, 3, 4):
        assert got[(v, "roll")]["ours"] == pytest.approx(got[(v, "roll")]["thesis"], abs=3.0)
        assert got[(v, "pitch")]["ours"] == pytest.approx(got[(v, "pitch")]["thesis"], abs=6.0)


def test_tables_json(capsys):
    assert main(["tables", "--vehicles", "1,3", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert isinstance(out, list) and out
    for rec in out:
        assert {"table", "vehicle", "quantity", "thesis", "ours"} <= set(rec)
    tables = {rec["table"] for rec in out}
    assert tables == {"4.1", "4.2", "chapter 7"}
    peak = next(r for r in out if r["table"] == "4.1" and r["vehicle"] == 3 and r["quantity"] == "peak_force")
    assert peak["thesis"] == thesis.TABLES["4.1"]["values"][3]["peak_force"]


def test_tables_text(capsys):
    assert main(["tables", "--vehicles", "1,2"]) == 0
    out = capsys.readouterr().out
    assert "Table 3.1" in out and "Table 3.2" in out and "Chapter 7" in out and "Table 4.1" not in out


@pytest.mark.parametrize("argv, words", [
    (["tables", "--vehicles", "9"], "unknown vehicle 9"),
    (["tables", "--vehicles", "1,two"], "unknown vehicle 'two'"),
    (["tables", "--gains", "printed"], "invalid choice: 'printed' (choose from 'computed', 'thesis')"),
])
def test_tables_refuses_bad_input(argv, words, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1


def test_gains_json(capsys):
    assert main(["gains", "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"K_r", "K_r_14", "K_e", "thesis"}
    assert np.shape(out["K_r"]) == (18, 4) and np.shape(out["K_r_14"]) == (14, 4) and np.shape(out["K_e"]) == (14, 8)
    assert set(out["thesis"]) == {"K_r", "K_r_14", "K_e"}
    assert out["thesis"]["K_r"] == np.asarray(thesis.K_R_18).tolist()
    assert np.allclose(out["K_r"][:14], out["K_r_14"])


def test_gains_text(capsys):
    assert main(["gains"]) == 0
    out = capsys.readouterr().out
    assert "K_e matches Appendix B to its printed digits" in out and "True" in out
    assert "theta'" in out and "-10900.107" in out


def test_gains_with_a_parameter_file(tmp_path, capsys):
    f = tmp_path / "p.toml"
    f.write_text("q_1 = 20.0\n")
    assert main(["gains", "--params", str(f), "--format", "json"]) == 0
    changed = json.loads(capsys.readouterr().out)
    assert main(["gains", "--format", "json"]) == 0
    base = json.loads(capsys.readouterr().out)
    assert changed["K_r"] != base["K_r"] and changed["K_e"] == base["K_e"]
