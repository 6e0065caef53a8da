"""The record pool (modelgen.simulation.records) and the lazy columns of a result (modelgen.results.Columns)."""

from __future__ import annotations

import gc
import pickle
import threading

import numpy as np
import pytest

import modelgen
from modelgen.errors import ParameterError
from modelgen.results import Columns
from modelgen.simulation import records
from modelgen.simulation.roads import SlantedBump
from modelgen.simulation.simulate import simulate, simulate_batch

BIG = (3001, 51)            # 1.2 MB: pooled
ROAD = SlantedBump(height=0.05, lr_delay=0.02)


@pytest.fixture
def pool():
    """A pool emptied before and after, with its default limit restored."""
    limit = records.record_pool_limit()
    records.release_record_memory()
    yield records
    records.set_record_pool_limit(limit)
    records.release_record_memory()


def _address(a):
    return a.__array_interface__["data"][0]


def test_a_block_comes_back_only_when_every_view_is_gone(pool):
    a = pool.record_array(BIG)
    a[:] = 1.0
    column = a[:, 7]                   # a view outlives its array
    where = _address(a)
    del a
    gc.collect()
    assert pool.record_pool_bytes() == 0
    b = pool.record_array(BIG)         # not the held block: fresh memory
    assert _address(b) != where
    b[:] = 2.0
    assert np.all(column == 1.0)
    del column
    gc.collect()
    assert pool.record_pool_bytes() == 8 * BIG[0] * BIG[1]
    c = pool.record_array(BIG)         # now it is handed out again
    assert _address(c) == where and pool.record_pool_bytes() == 0


def test_small_arrays_and_a_zero_limit_bypass_the_pool(pool):
    small = pool.record_array((10, 3))
    assert small.shape == (10, 3) and small.dtype == np.float64 and small.flags.owndata
    pool.set_record_pool_limit(0)
    big = pool.record_array(BIG)
    assert big.flags.owndata
    del big
    gc.collect()
    assert pool.record_pool_bytes() == 0


def test_the_limit_bounds_the_free_memory(pool):
    size = 8 * BIG[0] * BIG[1]
    pool.set_record_pool_limit(3 * size)
    arrays = [pool.record_array(BIG) for _ in range(5)]
    del arrays
    gc.collect()
    assert pool.record_pool_bytes() == 3 * size
    pool.set_record_pool_limit(size)           # lowering it drops the surplus now
    assert pool.record_pool_bytes() == size
    pool.release_record_memory()
    assert pool.record_pool_bytes() == 0


@pytest.mark.parametrize("bad", [-1, 1.5, "1", True, None])
def test_a_bad_limit_is_refused(pool, bad):
    with pytest.raises(ParameterError, match="record pool's limit"):
        pool.set_record_pool_limit(bad)


def test_threads_never_share_a_live_block(pool):
    """Many threads take, fill, check and drop blocks: no block is handed out while a thread still holds it."""
    errors = []

    def work(seed):
        rng = np.random.default_rng(seed)
        held = []
        for i in range(60):
            a = pool.record_array((int(rng.integers(1, 4)) * 4096, 4))
            a[:] = seed * 1000 + i
            held.append((a, seed * 1000 + i))
            if len(held) > 3:
                b, value = held.pop(int(rng.integers(0, len(held))))
                if not np.all(b == value):
                    errors.append(seed)
        for b, value in held:
            if not np.all(b == value):
                errors.append(seed)

    threads = [threading.Thread(target=work, args=(s,)) for s in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []


def test_columns_read_like_a_dict():
    block = np.arange(12.0).reshape(4, 3)
    inputs = np.arange(8.0).reshape(4, 2) + 100
    c = Columns({"a": (0, 0), "b": (0, 2), "u": (1, 1)}, (block, inputs))
    assert list(c) == ["a", "b", "u"] and len(c) == 3 and "b" in c and "z" not in c
    assert np.array_equal(c["b"], block[:, 2]) and np.array_equal(c["u"], inputs[:, 1])
    assert c["a"] is c["a"]                     # one view per name
    with pytest.raises(KeyError, match="z"):
        c["z"]
    plain = dict(c)
    assert list(plain) == ["a", "b", "u"] and np.array_equal(plain["a"], block[:, 0])
    back = pickle.loads(pickle.dumps(c))
    assert type(back) is dict and np.array_equal(back["u"], inputs[:, 1])


def test_columns_can_be_written_to():
    block = np.arange(12.0).reshape(4, 3)
    c = Columns({"a": (0, 0), "b": (0, 1), "c": (0, 2)}, (block,))
    c["d"] = np.zeros(4)
    del c["a"]
    assert list(c) == ["b", "c", "d"] and np.array_equal(c["c"], block[:, 2])
    c.update(e=np.ones(4))
    assert len(c) == 4 and np.array_equal(c["e"], np.ones(4))


def test_results_of_a_pooled_batch_stay_put_while_the_next_batch_runs(pool):
    """The first batch's columns are unchanged by a second batch that reuses freed blocks."""
    m = modelgen.load("vehicle7dof", verbose=False)
    base = m.parameter_vector()
    params = [base * (1 + 0.02 * i * (np.arange(base.size) == m.parameter_names.index("k_f")))
              for i in range(8)]
    first = simulate_batch(m, ROAD, 1.0, dt=1e-3, params=params, workers=2)
    kept = first[3].states["z"]
    copy = kept.copy()
    del first
    gc.collect()
    for _ in range(2):
        again = simulate_batch(m, ROAD, 1.0, dt=1e-3, params=params[::-1], workers=2)
        del again
        gc.collect()
    assert np.array_equal(kept, copy)
    one = simulate(m, ROAD, 1.0, dt=1e-3, params=params[3])      # and they are run 3's (the kernel's to rounding)
    assert np.max(np.abs(one.states["z"] - copy)) < 1e-12 * np.max(np.abs(copy))
    other = simulate(m, ROAD, 1.0, dt=1e-3, params=params[4])
    assert np.max(np.abs(other.states["z"] - copy)) > 1e-6 * np.max(np.abs(copy))
