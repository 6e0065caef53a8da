"""Parameter sets: Appendix A defaults, files that change some values, and refusal of bad input."""

import json
import subprocess
import sys

import pytest
from hypothesis import given, settings, strategies as st

from modelgen.thesis import transcription as thesis
from modelgen.errors import ParameterError
from modelgen.parameters import APPENDIX_A, ParameterSet


def test_defaults_are_appendix_a():
    defaults = APPENDIX_A.defaults()
    assert dict(defaults) == pytest.approx(thesis.APPENDIX_A, rel=0, abs=0)
    assert list(defaults) == list(thesis.APPENDIX_A)


def test_every_parameter_has_a_unit_and_a_rule():
    for spec in APPENDIX_A.values():
        assert spec.unit and spec.rule in ("positive", "nonnegative", "finite")
    for name in ("M_s", "M_1", "I_x", "k_t", "a", "t_r"):
        assert APPENDIX_A[name].rule == "positive"
    for name in ("c_f", "c_r"):
        assert APPENDIX_A[name].rule == "nonnegative"


@pytest.mark.parametrize("suffix, text", [
    (".toml", "k_f = 20000\nc_r = 0\n"),
    (".json", '{"k_f": 20000, "c_r": 0}'),
])
def test_file_changes_only_what_it_lists(tmp_path, suffix, text):
    path = tmp_path / f"p{suffix}"
    path.write_text(text)
    params = ParameterSet.from_file(path, APPENDIX_A)
    assert params["k_f"] == 20000 and params["c_r"] == 0
    assert params.changed() == {"k_f": 20000.0, "c_r": 0.0}


BAD_FILES = [
    ("unknown.toml", "kf = 1\n", "unknown parameter 'kf'; did you mean 'k_f'?"),
    ("string.toml", 'k_f = "stiff"\n', "parameter 'k_f' must be a number"),
    ("bool.json", '{"M_s": true}', "parameter 'M_s' must be a number"),
    ("inf.toml", "k_t = inf\n", "parameter 'k_t' must be finite"),
    ("nan.json", '{"a": NaN}', "parameter 'a' must be finite"),
    ("negmass.toml", "M_1 = -153\n", "parameter 'M_1' must be positive"),
    ("zeroinertia.json", '{"I_y": 0}', "parameter 'I_y' must be positive"),
    ("zerotrack.toml", "t_f = 0.0\n", "parameter 't_f' must be positive"),
    ("negdamp.toml", "c_f = -1\n", "parameter 'c_f' must be non-negative"),
    ("nested.toml", "[vehicle]\nk_f = 1\n", "'vehicle' is a table; a parameter file is one flat table"),
    ("dup.json", '{"k_f": 1, "k_f": 2}', "parameter 'k_f' is given twice"),
    ("syntax.toml", "k_f = = 3\n", "not valid TOML"),
    ("syntax.json", "{k_f: 3}", "not valid JSON"),
    ("list.json", "[1, 2]", "expected a table of name = value"),
    ("params.yaml", "k_f: 3\n", "must end in .toml or .json"),
]


@pytest.mark.parametrize("name, text, message", BAD_FILES)
def test_bad_files_are_refused_with_the_rule(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        ParameterSet.from_file(path, APPENDIX_A)
    assert message in str(info.value)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(ParameterError, match="cannot read parameter file"):
        ParameterSet.from_file(tmp_path / "absent.toml", APPENDIX_A)


def test_nothing_half_loaded(tmp_path):
    # The first entry is valid, the second is not: no set exists afterwards.
    path = tmp_path / "half.toml"
    path.write_text("k_f = 20000\nM_2 = -1\n")
    with pytest.raises(ParameterError, match="'M_2' must be positive"):
        ParameterSet.from_file(path, APPENDIX_A)
    assert APPENDIX_A.defaults()["k_f"] == 12480


def test_replace_validates():
    p = APPENDIX_A.defaults()
    assert p.replace(k_f=1.0)["k_f"] == 1.0
    with pytest.raises(ParameterError, match="'k_f' must be positive"):
        p.replace(k_f=-1.0)
    with pytest.raises(ParameterError, match="unknown parameter 'K_f'"):
        p.replace(K_f=1.0)


@settings(max_examples=40, deadline=None)
@given(st.dictionaries(st.sampled_from(sorted(APPENDIX_A)),
                       st.floats(min_value=1e-6, max_value=1e6, allow_nan=False), max_size=8))
def test_any_valid_change_round_trips_through_json(tmp_path_factory, changes):
    path = tmp_path_factory.mktemp("p") / "p.json"
    path.write_text(json.dumps(changes))
    params = ParameterSet.from_file(path, APPENDIX_A)
    for name, spec in APPENDIX_A.items():
        assert params[name] == changes.get(name, spec.value)


@pytest.mark.parametrize("name, text, message", BAD_FILES[:6])
def test_cli_refuses_bad_file_with_status_2_and_no_traceback(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "modelgen", "matrices", "--params", str(path)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert proc.stdout == ""
