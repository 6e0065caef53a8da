"""simulate_batch checks its parameter vectors as one table: it accepts exactly what the per-run check accepts."""

import numpy as np
import pytest
from _codegen_support import HAVE_COMPILER
from hypothesis import given, settings
from hypothesis import strategies as st

import modelgen
from modelgen.errors import ParameterError, ShapeError
from modelgen.parameters import MAX_MAGNITUDE, MIN_POSITIVE
from modelgen.simulation.roads import SlantedBump
from modelgen.simulation.simulate import _checked_table, simulate_batch

pytestmark = [pytest.mark.compiler,
              pytest.mark.skipif(not HAVE_COMPILER, reason="no C compiler found (install gcc; CI has one)")]

#: values that break one rule or bound or other, and values at the edges that every rule of theirs accepts
ODD = [0.0, -0.0, -1.0, MIN_POSITIVE, MIN_POSITIVE / 2, MAX_MAGNITUDE, MAX_MAGNITUDE * 1.5, -MAX_MAGNITUDE,
       np.inf, -np.inf, np.nan, 1e-300]


@pytest.fixture(scope="module")
def passive():
    return modelgen.load("vehicle7dof", verbose=False)


def _each_accepted(model, table) -> bool:
    """The reference: every row through the per-run check (a cache of checked vectors emptied first)."""
    model._vectors.clear()
    try:
        for row in table:
            model.parameter_vector(row)
    except ParameterError:
        return False
    return True


@settings(max_examples=60, deadline=None)
@given(cells=st.lists(st.tuples(st.integers(0, 7), st.integers(0, 24), st.sampled_from(ODD)), max_size=3))
def test_the_table_accepts_what_each_run_check_accepts(passive, cells):
    table = np.tile(passive.parameter_vector(), (8, 1))
    for row, col, value in cells:
        table[row, col] = value
    got = _checked_table(passive, list(table))
    assert (got is not None) == _each_accepted(passive, table)
    if got is not None:
        assert np.array_equal(np.array(got), table)


def test_a_refused_run_is_named_as_without_the_table(passive):
    ps = [passive.parameter_vector() for _ in range(6)]
    ps[4] = ps[4].copy()
    ps[4][passive.parameter_names.index("k_f")] = -1.0
    assert _checked_table(passive, ps) is None
    with pytest.raises(ParameterError) as batch:
        simulate_batch(passive, SlantedBump(height=0.05), 0.1, dt=1e-3, params=ps)
    with pytest.raises(ParameterError) as alone:
        passive.parameter_vector(ps[4])
    assert str(batch.value) == str(alone.value) and "'k_f'" in str(alone.value)


def test_runs_from_the_table_are_the_runs_checked_one_by_one(passive):
    rng = np.random.default_rng(3)
    base = passive.parameter_vector()
    ps = [base * rng.uniform(0.9, 1.1, base.size) for _ in range(10)]
    assert _checked_table(passive, ps) is not None
    road = SlantedBump(height=0.05)
    table = simulate_batch(passive, road, 0.3, dt=1e-3, params=ps, workers=1)
    lists = simulate_batch(passive, road, 0.3, dt=1e-3, params=[list(p) for p in ps], workers=1)   # not a table
    assert _checked_table(passive, [list(p) for p in ps]) is None
    for a, b in zip(table, lists):
        assert np.array_equal(a.t, b.t)
        assert all(np.array_equal(a.states[n], b.states[n]) for n in a.states)


def test_runs_sharing_one_problem_are_the_runs_simulated_one_by_one(passive):
    """The batch shares one Problem where every run has the same road, controller and start (a value or a list of
    one); each run is then bit for bit its own simulate(), and so are runs given the same things as lists of N."""
    from modelgen.simulation.simulate import simulate
    from modelgen.thesis.vehicles import vehicle
    rng = np.random.default_rng(11)
    v4 = vehicle(4)
    base = passive.parameter_vector(v4.params)
    ps = [base * rng.uniform(0.95, 1.05, base.size) for _ in range(6)]
    road = SlantedBump(height=0.05)
    x0 = np.zeros(passive.n_x)
    x0[passive.state_names.index("zd")] = 0.1
    runs = {
        "one of each": dict(roads=road, controllers=v4.controller, x0=x0),
        "lists of one": dict(roads=(road,), controllers=[v4.controller], x0=x0[None, :]),
        "lists of N": dict(roads=[road] * 6, controllers=[v4.controller] * 6, x0=np.tile(x0, (6, 1))),
    }
    for label, kw in runs.items():
        got = simulate_batch(passive, kw["roads"], 0.2, dt=1e-3, params=ps, controllers=kw["controllers"], x0=kw["x0"],
                             workers=2)
        for p, r in zip(ps, got):
            alone = simulate(passive, road, 0.2, dt=1e-3, params=p, controller=v4.controller, x0=x0)
            assert np.array_equal(r.t, alone.t), label
            for part in ("states", "outputs"):
                a, b = getattr(r, part), getattr(alone, part)
                assert list(a) == list(b) and all(a[n].tobytes() == b[n].tobytes() for n in a), (label, part)


def test_other_inputs_go_run_by_run(passive):
    p = passive.parameter_vector()
    assert _checked_table(passive, [p]) is None                           # a single run: nothing to gain
    assert _checked_table(passive, [p, p[:-1]]) is None                  # a wrong size: the run's own message
    assert _checked_table(passive, [p, p.astype(np.float32)]) is not None
    assert _checked_table(passive, [p, {"k_f": 1.0}]) is None
    with pytest.raises(ShapeError, match=r"`params`: expected shape \(25,\) but found \(24,\)"):
        simulate_batch(passive, SlantedBump(height=0.05), 0.1, dt=1e-3, params=[p, p[:-1]])


def test_accepted_rows_is_accepted_of_every_value_of_a_row(passive):
    from modelgen.parameters import accepted, accepted_rows
    rng = np.random.default_rng(5)
    names = passive.parameter_names
    table = np.tile(passive.parameter_vector(), (40, 1))
    for row in range(0, 40, 2):                          # half the rows with an odd value somewhere
        table[row, rng.integers(len(names))] = ODD[rng.integers(len(ODD))]
    cat = passive.catalogue
    reference = np.array([all(accepted(cat[n], table[r, j]) for j, n in enumerate(names)) for r in range(40)])
    assert np.array_equal(accepted_rows(cat, names, table), reference)
    assert not reference.all() and reference.any()


def test_accepted_rows_of_every_rule_at_its_edges_and_of_a_rule_without_an_interval(monkeypatch):
    """The columns' intervals against accepted() value by value, for each rule at its edges (a catalogue with all
    three); and a rule the intervals do not know goes through accepted() column by column, as before."""
    from modelgen import parameters as P
    edges = [0.0, -0.0, 1.0, -1.0, MIN_POSITIVE, np.nextafter(MIN_POSITIVE, 0), 5e-324, MAX_MAGNITUDE,
             np.nextafter(MAX_MAGNITUDE, np.inf), -MAX_MAGNITUDE, np.nextafter(-MAX_MAGNITUDE, -np.inf), np.inf,
             -np.inf, np.nan, 1e-300, -2e-13]
    specs = [P.ParameterSpec(f"p_{rule}", 1.0, "-", rule, "test") for rule in ("positive", "nonnegative", "finite")]
    cat = P.Catalogue("test", specs)
    names = [s.name for s in specs]
    grid = np.array(np.meshgrid(edges, edges, edges, indexing="ij")).reshape(3, -1).T   # every triple of edges
    reference = np.array([all(P.accepted(s, v) for s, v in zip(specs, row)) for row in grid])
    assert np.array_equal(P.accepted_rows(cat, names, grid), reference)
    assert np.array_equal(P.accepted_rows(cat, names[::-1], grid[:, ::-1]), reference)   # the names' own order
    assert reference.any() and not reference.all()

    monkeypatch.setitem(P.RULES, "below_two", ("must be below 2", lambda v: v < 2))
    odd = P.ParameterSpec("p_odd", 1.0, "-", "below_two", "test")
    cat = P.Catalogue("test", specs + [odd])
    table = np.ones((16, 4))
    table[:, 3] = [1.0, 3.0, -5.0, np.nan, 1.999, 2.0, 1e13, -1e13, 0.5, np.inf, -np.inf, 1.0, 2.5, 1.0, 0.0, 7.0]
    reference = np.array([all(P.accepted(s, v) for s, v in zip(specs + [odd], row)) for row in table])
    assert P._column_bounds(cat, tuple(names + ["p_odd"])) is None
    assert np.array_equal(P.accepted_rows(cat, names + ["p_odd"], table), reference)
    assert reference.any() and not reference.all()


def test_accepted_rows_of_a_plain_mapping_of_specs():
    """A catalogue without attributes of its own (a dict of specs): the intervals are made each time."""
    from modelgen import parameters as P
    specs = {"a": P.ParameterSpec("a", 1.0, "-", "positive", "test"), "b": P.ParameterSpec("b", 1.0, "-", "finite", "t")}
    table = np.array([[1.0, -5.0], [0.0, 1.0], [1.0, np.inf]])
    assert P.accepted_rows(specs, ["a", "b"], table).tolist() == [True, False, False]
