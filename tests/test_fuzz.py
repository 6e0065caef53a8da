"""Fuzz tests of the public API and the command line: random good and bad input ends in a typed error or a correct result.

Every call runs in a child process (``tests/_fuzz_worker.py``), one after
another in the same child (which pays the imports and the sympy derivation
once) and a new child after one dies, so that a crash is seen as a signal of
that call and not as the end of the test run. Asserted of every call: a
:class:`~modelgen.errors.ModelgenError` (on the command line, status 2 with
one line on stderr and nothing on stdout) or a result that passes the
worker's checks (finite, the contracted time grid, the requested outputs,
agreement with the numpy reference backend running the same method); never a
crash, a hang, a traceback, or a NaN or infinity without an error.

``MODELGEN_FUZZ_EXAMPLES`` sets the number of calls of each test (default
40: about a minute in all); ``MODELGEN_FUZZ_REPORT=path`` appends the counts
of outcomes to a JSON-lines file; ``MODELGEN_FUZZ_KEEP_GOING=1`` (a counting
run by hand) records failures in that report instead of stopping at the first.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import re
import select
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings, strategies as st

from _codegen_support import needs_compiler
from modelgen.parameters import APPENDIX_A
from modelgen.simulation.roads import SampledRoad, SlantedBump, Step

EXAMPLES = int(os.environ.get("MODELGEN_FUZZ_EXAMPLES", "40"))
WORKER = Path(__file__).with_name("_fuzz_worker.py")
#: Hypothesis without shrinking: a shrink step that crashes the child would restart it (and its imports) each time.
FUZZ = settings(max_examples=EXAMPLES, deadline=None, phases=(Phase.explicit, Phase.reuse, Phase.generate),
                suppress_health_check=list(HealthCheck))
#: The outcomes that fail a test (see tests/_fuzz_worker.py): everything but a clean refusal or a correct result.
#: ``"unstable"`` (a fixed step outside the method's stability region, accepted) is counted and reported, not
#: failed: refusing such a step, naming the largest stable one, is item 2 of issue 10, not yet on this branch.
BAD = ("crash", "hang", "untyped", "wrong")


class Worker:
    """A child process that runs cases one at a time; restarted after it dies, so every case gets a fresh answer."""

    def __init__(self, kind, timeout):
        self.kind, self.timeout, self.proc = kind, timeout, None
        self.counts = Counter()
        self.failures = []
        self.unstable = []
        self.refusals = Counter()

    def _start(self):
        self.proc = subprocess.Popen([sys.executable, str(WORKER), self.kind], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    def run(self, case):
        """``(outcome, detail)`` of one case."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        data = pickle.dumps(case)
        try:
            self.proc.stdin.write(len(data).to_bytes(4, "big") + data)
            self.proc.stdin.flush()
        except BrokenPipeError:
            pass
        ready, _, _ = select.select([self.proc.stdout], [], [], self.timeout)
        line = self.proc.stdout.readline() if ready else b""
        if line:
            rec = json.loads(line)
            outcome, detail = rec["outcome"], rec["detail"]
        elif not ready:
            self.proc.kill()
            self.proc.wait()
            outcome, detail = "hang", f"no answer within {self.timeout} s"
        else:
            code = self.proc.wait()
            err = self.proc.stderr.read().decode(errors="replace")[-2000:]
            outcome, detail = "crash", f"{'signal' if code < 0 else 'exit'} {abs(code)}: {err}"
        if outcome in ("hang", "crash"):
            self.proc = None
        self.counts[outcome] += 1
        if outcome == "refused":
            words = re.sub(r"\{dir\}/\S+", "FILE", detail).replace("python -m ", "").split()
            self.refusals[" ".join(words[:6])[:70]] += 1
        return outcome, detail

    def close(self, name):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        summary = {"test": name, "tries": sum(self.counts.values()), **self.counts, "failures": self.failures[:20],
                   "unstable": self.unstable[:5],
                   "refusals": dict(self.refusals.most_common(40))}
        print("\nfuzz counts: " + json.dumps(summary))
        path = os.environ.get("MODELGEN_FUZZ_REPORT")
        if path:
            with open(path, "a") as f:
                f.write(json.dumps(summary) + "\n")


@pytest.fixture(scope="module")
def api_worker():
    w = Worker("api", timeout=300)
    yield w
    w.close("simulate")


@pytest.fixture(scope="module")
def cli_worker():
    w = Worker("cli", timeout=600)
    yield w
    w.close("command line")


def _verdict(worker, outcome, detail, case):
    """Fail on a bad outcome; with ``MODELGEN_FUZZ_KEEP_GOING`` set (a counting run by hand), note it and go on."""
    message = f"{outcome}: {detail}\n  case: {_short(case)}"
    if outcome == "unstable":
        worker.unstable.append(message)
    if outcome in BAD and os.environ.get("MODELGEN_FUZZ_KEEP_GOING"):
        worker.failures.append(message)
        return
    assert outcome not in BAD, message


def _short(case):
    text = repr(case)
    return text if len(text) < 1500 else text[:1500] + "..."


# Values ---------------------------------------------------------------------------------------

_floats_anywhere = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-300, 1e-12, 1e12, 1.7e308, -1.0, math.nan, math.inf, -math.inf]))
_junk = st.one_of(st.none(), st.booleans(), st.text(max_size=5), st.just(2 ** 70), st.just(-(2 ** 70)),
                  st.just(10 ** 400), st.just(1j), st.just([1.0]), st.just({}), st.just(np.float64(np.nan)))
_ints = st.one_of(st.integers(-3, 100), st.sampled_from([0, -1, 2 ** 31, 2 ** 62, 2 ** 63 - 1, 2 ** 63, 2 ** 64, 2 ** 70]),
                  st.builds(np.int64, st.integers(-5, 50)), st.just(np.uint64(2 ** 64 - 1)))
_any_value = st.one_of(_floats_anywhere, _ints, _junk)

_names = sorted(APPENDIX_A)
_param_values = st.one_of(
    st.floats(1e-6, 1e6),                                           # plausible
    st.floats(-1e6, 1e6),                                           # often against the rule
    st.sampled_from([0.0, 1e-12, 1e12, 5e-324, 1e308, 1.7e308, -876.0, 1e13, 9.9e-13]),
    _floats_anywhere, _ints, _junk)
_params = st.one_of(
    st.none(),
    st.dictionaries(st.sampled_from(_names + ["c_low", "p_s", "kf", "", "M_S"]), _param_values, max_size=4),
    st.dictionaries(st.sampled_from(_names), st.floats(0.5, 2.0).map(lambda f: f), max_size=3).map(
        lambda d: {k: APPENDIX_A[k].value * v for k, v in d.items()}),
    st.tuples(st.just("__marker__"), st.just("defaults")),
    st.tuples(st.just("__marker__"), st.just("scaled_defaults"),
              st.lists(st.sampled_from([1.0, 1.0, 0.5, 2.0, -1.0, 0.0, 1e-20, 1e20, math.nan]), min_size=1, max_size=4),
              st.sampled_from(["float64", "float32", "int64", "int32", "uint8", "complex128", "bool", "object"])),
    st.tuples(st.just("__marker__"), st.just("wrong_length"), st.sampled_from([-1, 1, 100])),
    st.just([1.0, 2.0]), st.just("M_s=1"), st.just(7))

_roads = st.one_of(
    st.builds(SlantedBump, height=st.floats(1e-4, 0.2), length=st.floats(1e-3, 5.0), lr_delay=st.floats(0, 0.1)),
    st.builds(Step, height=st.floats(1e-4, 0.2), rise=st.sampled_from([0.0, 1e-6, 0.01, 0.5])),
    st.builds(lambda n, h: SampledRoad(t=np.linspace(0, 1, n), heights_table=np.full((4, n), h)),
              st.integers(2, 20), st.floats(-0.1, 0.1)),
    st.none(), st.just(3), st.just("bump"))

_method = st.one_of(st.sampled_from(["rk4", "rk4", "rk4", "kutta-merson", "kutta-merson-adaptive", "radau", "bdf",
                                     "linear"]),
                    st.sampled_from(["RK4", "euler", "", None, 4]))
_option_names = ["record_every", "max_steps", "blowup", "rtol", "atol", "h_min", "discretisation", "max_substeps",
                 "bogus"]
_option_values = st.one_of(_any_value, st.integers(1, 5), st.floats(1e-8, 1e-3), st.sampled_from(["rk4", "foh"]))
_x0 = st.one_of(st.none(), st.none(),
                st.lists(st.floats(-0.01, 0.01), min_size=18, max_size=18).map(np.array),
                st.lists(st.floats(-0.01, 0.01), min_size=1, max_size=20),
                st.just(np.full(18, np.nan)), st.just(np.full(18, 1e300)), st.just(np.zeros(18, dtype=int)),
                st.just("zeros"), st.just([[0.0] * 18]))
_outputs = st.one_of(st.none(), st.just(()),
                     st.tuples(st.just("__marker__"), st.just("outputs"), st.lists(st.integers(0, 200), max_size=4)),
                     st.just(("z", "nonsense")), st.just("z"), st.just([1, 2]))
_controller = st.one_of(st.none(), st.none(), st.none(),
                        st.tuples(st.just("__marker__"), st.just("controller"), st.integers(0, 10 ** 6),
                                  st.integers(1, 8), st.integers(0, 4)),
                        st.just("K"))


_good_params = st.one_of(
    st.none(),
    st.dictionaries(st.sampled_from(_names), st.floats(0.5, 2.0), max_size=3).map(
        lambda d: {k: APPENDIX_A[k].value * v for k, v in d.items()}),
    st.tuples(st.just("__marker__"), st.just("defaults")),
    st.tuples(st.just("__marker__"), st.just("scaled_defaults"), st.lists(st.floats(0.8, 1.25), min_size=1, max_size=3),
              st.just("float64")))
_good_options = {
    "rk4": {"record_every": st.integers(1, 7), "max_steps": st.integers(10 ** 4, 2 ** 63 - 1),
            "blowup": st.floats(10.0, 1e9)},
    "kutta-merson-adaptive": {"rtol": st.floats(1e-9, 1e-3), "atol": st.floats(1e-12, 1e-6),
                              "record_every": st.integers(1, 3)},
    "radau": {"rtol": st.floats(1e-8, 1e-3)},
    "linear": {"discretisation": st.sampled_from(["rk4", "foh"]), "max_substeps": st.integers(1, 64)},
}
_good_options["kutta-merson"] = _good_options["rk4"]
_good_options["bdf"] = _good_options["radau"]


@st.composite
def api_case(draw):
    """One call of ``simulate`` or ``simulate_batch``: good arguments, then none, one or two of them replaced by bad ones."""
    method = draw(st.sampled_from(["rk4", "rk4", "kutta-merson", "kutta-merson-adaptive", "radau", "bdf", "linear"]))
    model = ("numpy", "vehicle7dof") if method == "linear" else \
        draw(st.sampled_from([("c", "vehicle7dof")] * 4 + [("c", "vehicle7dof_onoff")]))
    fn = draw(st.sampled_from(["simulate"] * 5 + ["batch"]))
    t_end = draw(st.floats(0.002, 0.3))
    kw = {"dt": draw(st.floats(5e-4, 0.01))}
    if method in ("radau", "bdf") and draw(st.booleans()):
        del kw["dt"]
    kw["params"] = draw(_good_params)
    if draw(st.booleans()):            # the body and wheels anywhere near rest; the road heights are the road's
        kw["x0"] = draw(st.lists(st.floats(-0.01, 0.01), min_size=14, max_size=14).map(lambda v: np.array(v + [0.0] * 4)))
    if draw(st.booleans()):
        kw["outputs"] = draw(_outputs.filter(lambda o: o is None or o == () or isinstance(o, tuple) and o[:1] == ("__marker__",)))
    if method != "linear" and draw(st.integers(0, 3)) == 0:
        kw["controller"] = draw(_controller.filter(lambda c: isinstance(c, tuple)))
    for name, strategy in _good_options[method].items():
        if draw(st.integers(0, 3)) == 0:
            kw[name] = draw(strategy)
    if method in ("radau", "bdf"):
        # The default limit, MAX_STEPS = 1e7 solver steps of a Python-driven solver, lets a discontinuous
        # right-hand side (the on/off damper) or a huge t_end run for hours; the counting run found four.
        kw["max_steps"] = 2000
    road = draw(_roads.filter(lambda r: r is None or not isinstance(r, (int, str))))
    if fn == "batch":
        road = draw(st.one_of(st.just(road), st.lists(st.just(road), min_size=1, max_size=3)))
        if draw(st.booleans()):
            kw["workers"] = draw(st.integers(1, 3))
    bad = {
        "method": _method, "t_end": st.one_of(st.floats(0.002, 100.0), _any_value),
        "dt": st.one_of(st.floats(1e-3, 0.1), st.floats(1e-9, 1e-3), _any_value), "params": _params, "x0": _x0,
        "outputs": _outputs, "controller": _controller, "road": _roads, "backend": st.sampled_from(["c", "numpy", "cuda", 3]),
        "option": st.tuples(st.sampled_from(_option_names), _option_values),
        "model": st.sampled_from([("c", "no_such_model"), ("numpy", "vehicle7dof")]),
    }
    if fn == "batch":
        bad["workers"] = st.one_of(st.integers(-2, 0), _junk)
        bad["road"] = st.one_of(_roads, st.lists(_roads, min_size=1, max_size=2).map(lambda rs: ("__marker__", "generator", rs)),
                                st.lists(_roads, min_size=2, max_size=3))
        bad["params"] = st.one_of(_params, st.lists(_params, min_size=1, max_size=3))
    for name in draw(st.lists(st.sampled_from(sorted(bad)), max_size=2, unique=True)):
        value = draw(bad[name])
        if name == "method":
            method = value
        elif name == "t_end":
            t_end = value
        elif name == "road":
            road = value
        elif name == "model":
            model = value
        elif name == "option":
            kw[value[0]] = value[1]
        else:
            kw[name] = value
    slow = method in ("radau", "bdf", "linear") or model[0] == "numpy" or kw.get("backend") == "numpy"
    if slow and isinstance(t_end, float) and t_end > 0.05:
        t_end = 0.05                    # the Python-side loops are slow; a short run shows the same refusals
    return {"fn": fn, "model": model, "road": road, "t_end": t_end, "method": method, "kw": kw}


@needs_compiler
@FUZZ
@given(case=api_case())
def test_fuzz_simulate(api_worker, case):
    outcome, detail = api_worker.run(case)
    _verdict(api_worker, outcome, detail, case)


# The command line -------------------------------------------------------------------------------

def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, int):
        return str(v)
    return json.dumps(str(v))


@st.composite
def params_file(draw):
    plausible = st.sampled_from(_names).flatmap(lambda n: st.tuples(st.just(n), st.floats(0.5, 2.0).map(
        lambda f: APPENDIX_A[n].value * f)))
    values = dict(draw(st.lists(plausible, max_size=4)))
    values.update(draw(st.dictionaries(st.sampled_from(_names + ["kf", "c_low"]),
                                       st.one_of(st.floats(-1e13, 1e13), _floats_anywhere, st.sampled_from(
                                           [2 ** 70, 10 ** 400, -1, 0, True, "stiff", 1e12, 1e-12, 1e13])),
                                       max_size=draw(st.sampled_from([0, 0, 1, 2])))))
    fmt = draw(st.sampled_from(["toml", "toml", "json", "json", "raw", "hostile", "special"]))
    suffix = draw(st.sampled_from([".toml", ".json"] * 4 + [".yaml", "", ".TOML"]))
    if fmt == "toml":
        data = "".join(f"{k} = {_toml_value(v)}\n" for k, v in values.items()).encode()
    elif fmt == "json":
        data = json.dumps(values).encode()
    elif fmt == "raw":
        data = draw(st.binary(max_size=64))
    elif fmt == "hostile":
        n = draw(st.sampled_from([10, 1000, 100_000]))
        data = draw(st.sampled_from([
            b"[" * n + b"]" * n, b"x = " + b"[" * n + b"]" * n, b'{"a": ' * n + b"1" + b"}" * n,
            b"k_f = " + b"9" * n, b'{"k_f": ' + b"9" * n + b"}", b"[vehicle]\nk_f = 1\n", b"k_f = 1\nk_f = 2\n",
            b'{"k_f": 1, "k_f": 2}', b"\xff\xfe k_f = 1", b"k_f = 1\n" + b"#" * (1024 ** 2)]))
    else:
        return {"name": "special" + suffix, "kind": draw(st.sampled_from(["fifo", "zero", "dir", "missing"]))}
    return {"name": "p" + suffix, "kind": "bytes", "data": data}


_tokens = st.sampled_from(["--format", "json", "text", "xml", "--params", "--vehicles", "1", "1,2", "9", "x", "",
                           "--gains", "thesis", "computed", "printed", "--seed", "-1", "3", "1e3",
                           "99999999999999999999999", "--bogus", "-"])


@st.composite
def cli_case(draw):
    command = draw(st.sampled_from(["matrices"] * 12 + ["tables"] * 2 + ["gains", "crosscheck", "nonsense"]))
    argv = [command]
    f = None
    if command in ("matrices", "tables", "gains") and draw(st.integers(0, 4)) > 0:
        f = draw(params_file())
        argv += ["--params", "{dir}/" + f["name"]]
    if command == "tables":
        argv += ["--vehicles", draw(st.sampled_from(["1", "2", "5", "1,3", "0", "one", ""]))]
    argv += ["--format", draw(st.sampled_from(["json", "json", "text"]))]
    if draw(st.integers(0, 3)) == 0:
        argv += draw(st.lists(_tokens, max_size=3))
    if command in ("gains", "crosscheck") and draw(st.integers(0, 2)) > 0:
        argv += ["--bogus"]             # the slow commands mostly end at the argument parser
    if command == "crosscheck" and "--bogus" not in argv:
        argv += ["--seed", draw(st.sampled_from(["-1", "0", "x", str(2 ** 70), "7"]))]
    return {"argv": argv, "file": None if f is None or f.get("kind") == "missing" else f}


@FUZZ
@given(case=cli_case())
def test_fuzz_command_line(cli_worker, case):
    outcome, detail = cli_worker.run(case)
    _verdict(cli_worker, outcome, detail, case)


def test_the_harness_reports_a_killed_child_as_a_crash_and_runs_the_rest():
    """The harness itself: a child killed by a signal is the crash of that case; the next case gets a new child."""
    refused = {"argv": ["matrices", "--format", "json", "--params", "{dir}/p.toml"],
               "file": {"name": "p.toml", "kind": "bytes", "data": b"k_f = -1\n"}}
    w = Worker("cli", timeout=300)
    try:
        outcomes = [w.run(c) for c in (refused, {"argv": ["__kill__"], "file": None}, refused)]
    finally:
        w.close("harness")
    assert [o for o, _ in outcomes] == ["refused", "crash", "refused"]
    assert outcomes[1][1].startswith("signal 9")
    assert "parameter 'k_f' must be positive" in outcomes[0][1]
