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


# Files that are not plain parameter files, and values beyond the bounds -------------------------

from modelgen.parameters import (MAX_FILE_BYTES, MAX_MAGNITUDE, MIN_POSITIVE, Catalogue, ParameterSpec,
                                 catalogue_from_names)

_HOSTILE = [
    ("subnormal.toml", "I_x = 5e-324\n", "parameter 'I_x' must be at least 1e-12"),
    ("huge.toml", "a = 1e308\nb = 1e308\n", "parameter 'a' must be at most 1e+12 in magnitude"),
    ("nearmax.toml", "k_f = 1.7e308\n", "parameter 'k_f' must be at most 1e+12 in magnitude"),
    ("digits.toml", "k_f = " + "9" * 400 + "\n", "parameter 'k_f' must be at most 1e+12 in magnitude (got an integer of 400 digits)"),
    ("digits.json", '{"k_f": ' + "9" * 400 + "}", "got an integer of 400 digits"),
    ("toolong.toml", "k_f = " + "9" * 5000 + "\n", "an integer is too long to read"),
    ("toolong.json", '{"k_f": ' + "9" * 5000 + "}", "an integer is too long to read"),
    ("overflow.json", '{"k_f": 1e400}', "parameter 'k_f' must be finite"),
    ("deep.json", "[" * 100_000 + "]" * 100_000, "nested too deeply to read"),
    ("deep.toml", "x = " + "[" * 100_000 + "]" * 100_000 + "\n", "nested too deeply to read"),
    ("deepobj.json", '{"a": ' * 50_000 + "1" + "}" * 50_000, "nested too deeply to read"),
    ("longkey.json", '{"' + "k" * 100_000 + '": 1}', "unknown parameter 'kkkk"),
    ("longstring.toml", 'k_f = "' + "x" * 100_000 + '"\n', "parameter 'k_f' must be a number (got str 'xxx"),
    ("date.toml", "k_f = 1979-05-27\n", "parameter 'k_f' must be a number (got date"),
]


@pytest.mark.parametrize("name, text, message", _HOSTILE, ids=[c[0] for c in _HOSTILE])
def test_hostile_files_are_refused_in_one_short_line(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        ParameterSet.from_file(path, APPENDIX_A)
    text = str(info.value)
    assert message in text and str(path) in text
    assert "\n" not in text and len(text) < 400 + len(str(path))


def test_non_utf8_bytes(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'# \xe9\nk_f = 1\n')
    with pytest.raises(ParameterError, match=r"not UTF-8 text \(byte 2\)"):
        ParameterSet.from_file(path, APPENDIX_A)


def test_file_over_the_size_limit(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text("k_f = 1\n" + "#" * MAX_FILE_BYTES + "\n")
    with pytest.raises(ParameterError, match=f"more than the limit of {MAX_FILE_BYTES} bytes"):
        ParameterSet.from_file(path, APPENDIX_A)
    path.write_text("k_f = 20000\n" + "#" * (MAX_FILE_BYTES - 20) + "\n")
    assert ParameterSet.from_file(path, APPENDIX_A)["k_f"] == 20000


def test_only_regular_files_are_read_and_a_fifo_does_not_block(tmp_path):
    # In a subprocess with a timeout: a FIFO that blocked `open` would hang this test, not the suite.
    script = f"""
import os, sys
from modelgen.errors import ParameterError
from modelgen.parameters import APPENDIX_A, ParameterSet
d = {str(tmp_path)!r}
os.mkfifo(os.path.join(d, "fifo.toml"))
os.symlink("/dev/zero", os.path.join(d, "zero.toml"))
os.mkdir(os.path.join(d, "dir.json"))
with open(os.path.join(d, "real.toml"), "w") as f:
    f.write("k_f = 20000\\n")
os.symlink(os.path.join(d, "real.toml"), os.path.join(d, "link.toml"))
for name in ("fifo.toml", "zero.toml", "dir.json", "link.toml"):
    try:
        print(name, ParameterSet.from_file(os.path.join(d, name), APPENDIX_A)["k_f"])
    except ParameterError as exc:
        print(name, exc)
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    assert "not a regular file (a FIFO)" in lines["fifo.toml"]
    assert "not a regular file (a character device)" in lines["zero.toml"]
    assert "not a regular file (a directory)" in lines["dir.json"]
    assert lines["link.toml"] == "20000.0"          # a link to a regular file is fine


def test_bounds_are_inclusive_and_apply_to_replace():
    p = APPENDIX_A.defaults()
    assert p.replace(k_f=MAX_MAGNITUDE, I_x=MIN_POSITIVE, c_f=0.0, q_7=1e-300)["k_f"] == MAX_MAGNITUDE
    with pytest.raises(ParameterError, match="'k_f' must be at most 1e\\+12"):
        p.replace(k_f=1.0000001 * MAX_MAGNITUDE)
    with pytest.raises(ParameterError, match="'M_s' must be at least 1e-12"):
        p.replace(M_s=0.99 * MIN_POSITIVE)
    with pytest.raises(ParameterError, match="'k_f' must be at most 1e\\+12 in magnitude \\(got an integer of 71 digits"):
        p.replace(k_f=10 ** 70)
    with pytest.raises(ParameterError, match="must be a mapping"):
        ParameterSet(APPENDIX_A, [("k_f", 1.0)])


def test_a_default_outside_the_bounds_is_refused():
    with pytest.raises(ParameterError, match="default of parameter 'm' must be at most"):
        ParameterSpec("m", 1e13, "kg", "positive", "mass")
    with pytest.raises(ParameterError, match="listed twice"):
        Catalogue("dup", [ParameterSpec("m", 1.0, "kg", "positive", ""), ParameterSpec("m", 2.0, "kg", "positive", "")])


def test_catalogue_from_names_takes_rules_from_specs_or_the_list():
    cat = catalogue_from_names("compiled", ["M_s", "x"], [900.0, -2.0], APPENDIX_A.values())
    assert cat["M_s"].rule == "positive" and cat["M_s"].value == 900.0 and cat["M_s"].unit == "kg"
    assert cat["x"].rule == "finite"
    with pytest.raises(ParameterError, match="'M_s' must be positive"):
        cat.defaults().replace(M_s=-1.0)
    assert cat.defaults().replace(x=-5.0)["x"] == -5.0
    ruled = catalogue_from_names("ruled", ["M_s", "x"], [900.0, 2.0], APPENDIX_A.values(), ["finite", "positive"])
    assert ruled["M_s"].rule == "finite" and ruled["x"].rule == "positive"
    with pytest.raises(ParameterError, match="2 parameter names, 1 defaults"):
        catalogue_from_names("short", ["a", "b"], [1.0])
    with pytest.raises(ParameterError, match="unknown rule 'big'"):
        catalogue_from_names("bad", ["a"], [1.0], rules=["big"])


_CLI_HOSTILE = [case for case in _HOSTILE if case[0] in ("subnormal.toml", "huge.toml", "nearmax.toml",
                                                          "digits.toml", "deep.json", "deep.toml")]


@pytest.mark.parametrize("name, text, message", _CLI_HOSTILE, ids=[c[0] for c in _CLI_HOSTILE])
def test_cli_refuses_hostile_file_with_status_2(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "modelgen", "matrices", "--format", "json", "--params", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert message in proc.stderr and str(path) in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert proc.stdout == ""
