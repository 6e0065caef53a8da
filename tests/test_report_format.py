"""How the report writes its numbers, captions and figures: printed values as printed, one number style, no stray markers."""

import re
from pathlib import Path

import numpy as np
import pytest

from modelgen.errors import ParameterError
from modelgen.report import figures
from modelgen.report import findings as fd
from modelgen.report.page import format_cell, format_fixed, slug
from modelgen.report.sections import KEY_POINTS, with_key_points
from modelgen.report.vehicles_table import VEHICLE_ROWS, table_caption
from modelgen.thesis import sweeps
from modelgen.thesis.study import CHAPTER6_TABLES, STUDY_TABLES
from modelgen.thesis.transcription import TABLES
from modelgen.thesis.transcription.printed import printed_decimals, printed_text

THESIS = Path(__file__).resolve().parents[1].parent / "shared" / "thesis.txt"


def _table_block(text: str, number: str) -> str:
    """The rows of thesis Table ``number`` as the text prints them (from its caption to the next blank run)."""
    start = text.index(f"\nTable {number}:")
    body = text[start:].split("\n\n", 2)[1]          # caption, blank line, the rows
    return body


@pytest.mark.skipif(not THESIS.is_file(), reason="the thesis text is not beside the repository")
def test_printed_text_is_the_thesis_s_own_digits():
    text = THESIS.read_text(encoding="utf-8")
    checked = 0
    for number, table in TABLES.items():
        block = _table_block(text, number)
        tokens = set(re.findall(r"-?\d*\.\d+|-?\d+", block.replace("..", ".")))
        for kind in ("values", "improvement"):
            for vehicle, row in table[kind].items():
                for quantity, value in row.items():
                    literal = printed_text(number, kind, vehicle, quantity)
                    if value is None:
                        assert literal is None
                        continue
                    as_printed = re.sub(r"^(-?)0\.", r"\1.", literal)     # the thesis drops the leading zero
                    assert as_printed in tokens or literal in tokens, (number, kind, vehicle, quantity, literal)
                    assert float(literal) == value
                    checked += 1
    assert checked > 200
    assert printed_text("3.2", "values", 1, "peak_force") == "2222.9"
    assert printed_text("3.2", "values", 1, "J2") == "0.2800" and printed_decimals("0.2800") == 4
    assert printed_text("3.2", "values", 2, "peak_force") == "1830.0" and printed_decimals("1830.0") == 1
    assert printed_decimals("31") == 0


def test_numbers_have_one_style():
    assert format_fixed(10790.3) == "10790" and format_fixed(-6072.0) == "-6072"
    assert format_fixed(0.1187) == "0.1187" and format_fixed(12.3456) == "12.35"
    assert format_fixed(2.3e-7) == "2.300e-07" and format_fixed(0.0) == "0"
    assert format_fixed(1.5e7) == "15000000"
    for value in np.geomspace(1e-4, 1e9, 60):
        for sign in (1, -1):
            text = format_fixed(sign * value)
            assert "e" not in text, text
            assert abs(float(text) / (sign * value) - 1) < 5e-4, (value, text)   # four significant digits kept
    assert format_cell(True) == "yes" and format_cell(np.bool_(False)) == "no"
    assert format_cell(None) == "-" and format_cell(float("nan")) == "-" and format_cell("2222.9") == "2222.9"


def test_markdown_anchors_follow_the_headings():
    assert slug("Tables: the thesis's values beside ours") == "tables-the-thesiss-values-beside-ours"
    assert slug("Actuator dynamics (chapter 5)") == "actuator-dynamics-chapter-5"
    assert slug("Beyond the thesis: random roads (ISO 8608)") == "beyond-the-thesis-random-roads-iso-8608"


def test_every_thesis_table_has_a_caption_with_its_road_and_vehicles():
    assert [r.number for r in VEHICLE_ROWS] == list(range(1, 9))
    for number, (road, active) in STUDY_TABLES.items():
        caption = table_caption(number)
        assert caption.startswith(f"Table {number}, {'slanted bump' if road == 'bump' else 'step'} ")
        assert f"vehicle {active} ({VEHICLE_ROWS[active - 1].name})" in caption
    for number, (road, shown, improved) in CHAPTER6_TABLES.items():
        caption = table_caption(number)
        assert ("slanted bump" in caption) == (road == "bump")
        for v in shown:
            assert f"vehicle {v} ({VEHICLE_ROWS[v - 1].name})" in caption
        assert ("repeats Table 3.1 or 3.2" in caption) == (2 in improved)
    with pytest.raises(ParameterError, match=r"`table` must be one of Tables 3.1, .*6.6 \(got '5.1'\)"):
        table_caption("5.1")
    from modelgen.thesis.vehicles import ALL_VEHICLES
    assert [r.number for r in VEHICLE_ROWS] == sorted(ALL_VEHICLES)


def test_sweep_grids_take_the_key_points_without_near_duplicates():
    for kind, keys in KEY_POINTS.items():
        grid = sweeps.sweep_values(kind)
        values = with_key_points(grid, keys)
        step = np.log(grid[1] / grid[0])
        assert set(keys) <= set(values)
        assert np.min(np.diff(np.log(values))) > 0.35 * step          # no two markers on top of each other
        assert values[0] == grid[0] and values[-1] == grid[-1]
        assert np.max(np.diff(np.log(values))) < 1.7 * step           # and no hole in the curve
    # the grid of 21 points puts 1.045 Hz beside 1 Hz: it goes
    assert not np.any(np.isclose(with_key_points(sweeps.sweep_values("omega"), KEY_POINTS["omega"]), 1.045, rtol=1e-3))


def test_titles_keep_numbers_with_their_words():
    title = ("Figure 4.12: roll response, varying phase between left and right tyres (vehicle 1, first order "
             "actuator τ_h = 0.1 s)")
    for width in range(30, 90, 3):
        lines = figures._wrap(title, width).splitlines()
        assert not any(line.rstrip().endswith(("vehicle", "Figure", "=", "τ_h")) for line in lines), lines
        assert not any(re.match(r"\s*(\d|=|s\)|Hz)", line) for line in lines[1:]), lines


def _captured(monkeypatch):
    figs = []

    def keep(fig, path, plt, rect=None, **layout):
        figs.append(fig)
        return path
    monkeypatch.setattr(figures, "_save", keep)
    return figs


def test_a_curve_that_is_zero_everywhere_is_listed_not_drawn_on_a_log_axis(monkeypatch, tmp_path):
    figs = _captured(monkeypatch)
    f = np.geomspace(0.1, 20, 50)
    figures.frequency_response_figure(f, {"σ = 0°": np.zeros(50), "σ = 90°": 1 / (1 + f)}, tmp_path / "a.png")
    ax = figs[-1].axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["σ = 0°: exactly 0 (not drawn)", "σ = 90°"]
    drawn = [line for line in ax.get_lines() if line.get_label() in labels]
    assert [len(line.get_xdata()) for line in drawn] == [0, 50]
    assert ax.get_yscale() == "log" and ax.get_ylim()[0] > 0
    figures.frequency_response_figure(f, {"σ = 0°": 1e-7 / (1 + f), "σ = 90°": 1 / (1 + f)}, tmp_path / "c.png")
    ax = figs[-1].axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["σ = 0°: at most 9.1e-08, below the axis", "σ = 90°"]
    assert ax.get_ylim()[0] > 1e-7
    figures.frequency_response_figure(f, {"a": 1 / (1 + f), "b": 2 / (1 + f)}, tmp_path / "b.png")
    assert [t.get_text() for t in figs[-1].axes[0].get_legend().get_texts()] == ["a", "b"]


def test_the_ideal_actuator_label_is_outside_the_curves_and_curves_above_it_are_explained(monkeypatch, tmp_path):
    figs = _captured(monkeypatch)
    x = np.geomspace(0.5, 20, 10)
    above = {"J1": np.linspace(20, 110, 10), "J2": np.linspace(10, 98, 10), "J1+J2+J3+J4": np.linspace(15, 101, 10)}
    note = figures.above_ideal_note(above)
    assert note.startswith("Above 100%: J1 (up to 110%)") and "J2 fall short" in note
    assert figures.above_ideal_note({"J2": np.linspace(10, 101.5, 5)}) == ""
    figures.sweep_figure(x, above, tmp_path / "c.png", note=note)
    [label] = [t for t in figs[-1].axes[0].texts if "ideal" in t.get_text()]
    assert label.get_position()[0] > 1.0            # in axes coordinates: right of the plotting area
    assert any(t.get_text().startswith("Above 100%") for t in figs[-1].texts)


def test_time_histories_leave_room_before_the_first_sample(monkeypatch, tmp_path):
    figs = _captured(monkeypatch)
    t = np.linspace(0.0, 1.0, 101)
    figures.time_history_figure(t, {"step": np.where(t >= 0, 0.05, 0.0)}, tmp_path / "d.png")
    assert figs[-1].axes[0].get_xlim()[0] < 0.0


def test_a_stated_reduction_is_explained_by_the_reading_that_gives_it_or_left_open():
    readings = {3: {"peak": 36.7, "overshoot": 87.9, "rebound": 60.0, "printout": 36.7},
                4: {"peak": 16.2, "overshoot": 38.7, "rebound": 50.0, "printout": 16.1, "other measurement": 15.4},
                8: {"peak": 12.4, "overshoot": 29.7, "rebound": 40.0, "printout": 12.4, "other measurement": 11.6}}
    stated = {3: 36.7, 4: 16.3, 8: 12.5}
    text = fd.reduction_gap_sentence(8, "step", "overshoot", "bounce", stated, readings)
    assert "the text states 12.5%, ours is 29.7%" in text
    assert "The stated number is the peak |s| (12.4%), which also gives the stated number of vehicles 3" in text
    stated[8] = 20.0
    text = fd.reduction_gap_sentence(8, "step", "overshoot", "bounce", stated, readings)
    assert "None of them comes within 1 point" in text and text.endswith("we have not found.")


def test_ledger_reasons_are_written_in_words_not_python():
    from modelgen.report.table_text import readable as _readable
    text = _readable("as for ('6.1', 5, 'improvement:peak_force') and ('3.2', 2, 'J1'); fed y = C D x_tilde "
                     "(measurement 'thesis') (modelgen.thesis.questions.vehicle2_question)")
    assert text == ("as for Table 6.1, vehicle 5, % improvement in peak force and Table 3.2, vehicle 2, J1; fed "
                    "y = C D x̃ (Three open questions, 3)")
    assert _readable("the evidence is modelgen.thesis.questions.vehicle2_question (report: Three open questions, 3): "
                     "x") == "the evidence is Three open questions, 3: x"


def test_peak_readings_refuse_what_they_cannot_read():
    from modelgen.thesis.peak_readings import peak_readings
    with pytest.raises(ParameterError, match="unknown motion 'yaw'"):
        peak_readings((4,), "bump", "yaw")
    with pytest.raises(ParameterError, match="unknown road 'ramp'"):
        peak_readings((4,), "ramp", "bounce")


def test_peak_readings_agree_with_the_study_and_with_the_signals_read_by_hand():
    from modelgen.thesis import study
    from modelgen.thesis.peak_readings import peak_readings
    readings = peak_readings((4,), "bump", "bounce")[4]
    [row] = [r for r in study.response_reductions("thesis", None, (4,))
             if (r["road"], r["measure"], r["motion"]) == ("bump", "peak", "bounce")]
    assert readings["peak"] == pytest.approx(row["ours"], rel=1e-12)
    z1 = study.simulate_vehicle(1, "bump", "thesis")["z"]
    z4 = study.simulate_vehicle(4, "bump", "thesis")["z"]
    assert z1.max() > -z1.min() and z4.max() > -z4.min()        # the bump lifts the body first
    assert readings["rebound"] == pytest.approx(100 * (1 - z4.min() / z1.min()), rel=1e-12)
    def at_lines(n, z):                       # every 20 ms from t = 0, on each vehicle's own time grid
        t = study.simulate_vehicle(n, "bump", "thesis").t
        return np.abs(z[np.isclose(np.mod(t + 1e-9, 0.02), 0.0, atol=1e-6)]).max()
    assert readings["printout"] == pytest.approx(100 * (1 - at_lines(4, z4) / at_lines(1, z1)), rel=1e-9)
    other = study.simulate_vehicle(4, "bump", "thesis", measurement="thesis")["z"]
    assert readings["other measurement"] == pytest.approx(100 * (1 - np.abs(other).max() / np.abs(z1).max()))
