"""The record pool (modelgen.simulation.records) and the lazy columns of a result (modelgen.results.Columns)."""

from __future__ import annotations

import gc
import os
import pickle
import threading
from pathlib import Path

import numpy as np
import pytest
from _fork_support import forked_answer, held_by_another_thread

import modelgen
from modelgen.errors import ParameterError
from modelgen.results import Columns
from modelgen.simulation import records
from modelgen.simulation.roads import SlantedBump
from modelgen.simulation.simulate import simulate, simulate_batch

BIG = (1237, 61)            # 0.6 MB: pooled, a size no other test records
MIN = records.MIN_POOLED_BYTES
ROAD = SlantedBump(height=0.05, lr_delay=0.02)


@pytest.fixture
def pool():
    """A pool emptied before and after, with its default limit restored."""
    limit = records.record_pool_limit()
    gc.collect()                       # earlier tests' garbage gives its blocks back first, then they go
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


def test_columns_read_like_a_mapping_and_pickle_as_a_dict():
    block = np.arange(12.0).reshape(4, 3)
    inputs = np.arange(8.0).reshape(4, 2) + 100
    c = Columns({"a": (0, 0), "b": (0, 2), "u": (1, 1)}, (block, inputs))
    assert list(c) == ["a", "b", "u"] and len(c) == 3 and "b" in c and "z" not in c
    assert np.array_equal(c["b"], block[:, 2]) and np.array_equal(c["u"], inputs[:, 1])
    assert c["a"] is c["a"]                     # one view per name
    with pytest.raises(KeyError, match="z"):
        c["z"]
    plain = c.plain()
    assert type(plain) is dict and list(plain) == ["a", "b", "u"] and np.array_equal(plain["a"], block[:, 0])
    back = pickle.loads(pickle.dumps(c))
    assert type(back) is dict and np.array_equal(back["u"], inputs[:, 1])


def test_a_result_made_from_its_fields_is_the_one_the_dataclass_makes():
    """``SimulationResult.from_fields`` (the compiled loops' way, without the frozen ``__init__``) gives the same result."""
    import dataclasses
    from modelgen.results import SimulationResult, SimulationStats
    t, stats = np.arange(3.0), SimulationStats("rk4", "c", 2)
    made = SimulationResult.from_fields(t, {"x": t}, {"y": 2 * t}, stats, {"model": "m"})
    init = SimulationResult(t=t, states={"x": t}, outputs={"y": 2 * t}, stats=stats, info={"model": "m"})
    assert [f.name for f in dataclasses.fields(made)] == [f.name for f in dataclasses.fields(init)]
    assert set(vars(made)) == set(vars(init))
    for f in dataclasses.fields(init):
        a, b = getattr(made, f.name), getattr(init, f.name)
        assert type(a) is type(b), f.name
        if f.name not in ("t", "states", "outputs"):
            assert a == b, f.name
    assert made.t is t and np.array_equal(made["y"], init["y"])
    assert made.sensitivities == {} and made.sensitivities is not SimulationResult.from_fields(t, {}, {}, stats, {}).sensitivities
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.t = t
    again = pickle.loads(pickle.dumps(made))
    assert np.array_equal(again.t, t) and again.info == {"model": "m"} and again.stats == stats
    assert dataclasses.replace(made, info={}).info == {} and made.info == {"model": "m"}


def test_a_compiled_result_reads_one_column_lazily_and_hands_out_plain_dicts():
    pandas = pytest.importorskip("pandas")
    r = simulate_batch("vehicle7dof", ROAD, 0.1, dt=1e-3, params=[None] * 4)[1]
    held = lambda name: type(object.__getattribute__(r, name)).__name__
    assert np.array_equal(r["z"], r["z"]) and held("states") == "Columns"     # result[name] makes no dict
    assert type(r.states) is dict and type(r.outputs) is dict and held("states") == "dict"
    frame = pandas.DataFrame(r.states)
    assert frame.shape == (r.t.size, len(r.states)) and np.array_equal(frame["z"].to_numpy(), r["z"])
    merged = r.outputs | {"extra": np.zeros(r.t.size)}
    assert len(merged) == len(r.outputs) + 1
    r.outputs["again"] = r.outputs["F_a"]       # a plain dict: written to as the hydraulic vehicle's are
    assert "again" in r


def test_a_failed_run_hands_its_calls_records_back_without_a_garbage_collection(pool):
    """A run that blows up keeps no frame of its call alive (its error has no traceback), so that the call's
    records come back to the pool as soon as the results are dropped."""
    m = modelgen.load("vehicle7dof", verbose=False)
    heights = [0.01] * 16
    heights[5] = 0.3
    roads = [SlantedBump(height=h, lr_delay=0.02) for h in heights]
    gc.disable()
    try:
        from modelgen.simulation.simulate import _problem
        small = simulate(m, roads[0], 0.5, dt=1e-3)
        limit = 2.0 * max(np.max(np.abs(v)) for v in small.states.values())     # above a 1 cm bump's, below 30 cm's
        problems = [_problem(m, r, 0.5, dt=1e-3, method="rk4", controller=None, params=None, x0=None, xc0=None,
                             outputs=None, backend=None, options={"blowup": limit}) for r in roads]
        del small
        gc.collect()
        pool.release_record_memory()
        from modelgen.simulation.lanes import run_lanes
        results = run_lanes(problems)
        assert isinstance(results[5], Exception) and results[5].__traceback__ is None
        assert not isinstance(results[4], Exception)
        del results
        assert pool.record_pool_bytes() > 0
    finally:
        gc.enable()


def test_a_block_given_back_while_the_pool_is_busy_is_filed_after():
    p = records._Pool(10 ** 9)
    block = np.empty(MIN, dtype=np.uint8)
    p.busy = True                               # as inside take, when a garbage collection frees a result
    p.give_back(block)
    assert p.pending == [block] and p.free == {}
    p.busy = False
    assert p.take(MIN) is block and p.pending == [] and p.held == 0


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


def test_pooled_blocks_start_on_the_alignment_the_kernel_streams_to(pool):
    sizes = [(MIN // 8 + k, 1) for k in (0, 1, 3, 7)] + [BIG]
    arrays = [pool.record_array(s) for s in sizes]
    assert all(_address(a) % records.ALIGNMENT == 0 for a in arrays)
    raw = [pool.aligned_bytes(n) for n in (1, 63, 64, 65, 4096 + 8)]
    assert [r.nbytes for r in raw] == [1, 63, 64, 65, 4104]
    assert all(_address(r) % records.ALIGNMENT == 0 for r in raw)


def test_records_written_with_streaming_stores_equal_those_written_plainly(pool, monkeypatch):
    """Pooled (64-byte aligned) records take the kernel's streaming stores; records 8 bytes past a line, which
    every copy of the kernel writes plainly, agree with them bit for bit in every column, on full blocks and
    on a last block of 5 live lanes."""
    from modelgen.simulation import lanes

    m = modelgen.load("vehicle7dof", verbose=False)
    base = m.parameter_vector()
    k_f = m.parameter_names.index("k_f")
    params = [base * (1 + 0.01 * i * (np.arange(base.size) == k_f)) for i in range(13)]
    streamed = simulate_batch(m, ROAD, 1.0, dt=1e-3, params=params, workers=1)
    offsets = []

    def off_the_line(shapes):
        out = []
        for shape in shapes:
            shape = (shape,) if isinstance(shape, int) else tuple(shape)
            nbytes = 8 * int(np.prod(shape))
            a = pool.aligned_bytes(nbytes + 64)[8:8 + nbytes].view(np.float64).reshape(shape)
            offsets.append(_address(a) % 64)
            out.append(a)
        return out

    monkeypatch.setattr(lanes, "record_arrays", off_the_line)
    plain = simulate_batch(m, ROAD, 1.0, dt=1e-3, params=params, workers=1)
    assert offsets and set(offsets) == {8}
    assert [r.info.get("lanes") for r in streamed] == [8] * 8 + [5] * 5
    for a, b in zip(streamed, plain):
        assert np.array_equal(a.t, b.t)
        for name in a.states:
            assert np.array_equal(a.states[name], b.states[name]), name
        for name in a.outputs:
            assert np.array_equal(a.outputs[name], b.outputs[name]), name


def _mapping_flags(address):
    """The VmFlags of the mapping of this process that holds ``address`` (Linux's /proc/self/smaps)."""
    inside = False
    with open("/proc/self/smaps") as f:
        for line in f:
            head = line.split(maxsplit=1)[0]
            if "-" in head and not head.endswith(":"):
                lo, hi = (int(x, 16) for x in head.split("-"))
                inside = lo <= address < hi
            elif inside and head == "VmFlags:":
                return line.split()[1:]
    raise AssertionError(f"no mapping holds {address:#x}")


def _has_huge_pages() -> bool:
    """Whether the kernel gives transparent huge pages at all (its setting not "never")."""
    try:
        return "[never]" not in Path("/sys/kernel/mm/transparent_hugepage/enabled").read_text()
    except OSError:
        return False


@pytest.mark.skipif(not records._HUGE or not Path("/proc/self/smaps").exists() or not _has_huge_pages(),
                    reason="Linux's transparent huge pages")
def test_a_kernel_block_s_record_is_one_block_from_a_huge_page_advised_as_such(pool):
    shapes = [3001, (3001, 18, 8), (3001, 0, 8), (3001, 4, 8), (3001, 47, 8)]   # a full block of the 3 s bump
    arrays = pool.record_arrays(shapes)                                       # at 1 ms, and an empty one
    empty = arrays.pop(2)
    assert empty.shape == (3001, 0, 8) and empty.size == 0
    assert [a.shape for a in arrays] == [(3001,), (3001, 18, 8), (3001, 4, 8), (3001, 47, 8)]
    assert all(a.dtype == np.float64 and a.flags.c_contiguous and a.flags.writeable for a in arrays)
    starts = [_address(a) for a in arrays]
    assert starts[0] % records.HUGE_PAGE == 0 and all(s % records.ALIGNMENT == 0 for s in starts)
    for a, b in zip(arrays, arrays[1:]):           # side by side: each from the first line after the one before
        assert _address(a) + a.nbytes <= _address(b) < _address(a) + a.nbytes + records.ALIGNMENT
    assert "hg" in _mapping_flags(starts[0])
    nbytes = _address(arrays[-1]) + arrays[-1].nbytes - starts[0]
    tail = starts[0] + nbytes - nbytes % records.HUGE_PAGE
    assert "hg" not in _mapping_flags(tail)           # the last part page stays small pages: no more memory used
    for k, a in enumerate(arrays):
        a[...] = k
    assert [float(a.min()) for a in arrays] == [float(a.max()) for a in arrays] == [0.0, 1.0, 2.0, 3.0]
    total = _address(arrays[-1]) + arrays[-1].nbytes - starts[0]
    kept = arrays[1][:, 3]                        # a view of one array keeps the whole block out of the pool
    del arrays, a, b, empty
    gc.collect()
    assert pool.record_pool_bytes() == 0 and np.all(kept == 1.0)
    del kept
    gc.collect()
    assert pool.record_pool_bytes() == total
    again = pool.record_arrays(shapes)            # and it is handed out again, whole
    assert _address(again[0]) == starts[0] and pool.record_pool_bytes() == 0


def test_without_huge_pages_or_a_mapping_a_large_block_is_numpy_s_memory(pool, monkeypatch):
    import mmap

    def refused(*args, **kwargs):
        raise OSError(12, "Cannot allocate memory")

    for setting in ("no huge pages", "mapping refused"):
        if setting == "no huge pages":
            monkeypatch.setattr(records, "_HUGE", False)
        else:
            monkeypatch.setattr(records, "_HUGE", True)
            monkeypatch.setattr(mmap, "mmap", refused)
        raw = pool.aligned_bytes(3 * records.HUGE_PAGE + 8)
        assert raw.nbytes == 3 * records.HUGE_PAGE + 8 and _address(raw) % records.ALIGNMENT == 0
        raw[:] = 7
        assert np.all(raw == 7)


def test_a_mapping_whose_huge_page_advice_is_refused_is_used_with_small_pages(pool, monkeypatch):
    import mmap

    advised = []

    class Unadvisable(mmap.mmap):             # a kernel that maps but does not take MADV_HUGEPAGE
        def madvise(self, *args):
            advised.append(args)
            raise OSError(22, "Invalid argument")

    monkeypatch.setattr(records, "_HUGE", True)
    monkeypatch.setattr(mmap, "mmap", Unadvisable)
    raw = pool.aligned_bytes(3 * records.HUGE_PAGE + 8)
    assert advised, "the advice was not asked for"
    assert raw.nbytes == 3 * records.HUGE_PAGE + 8 and _address(raw) % records.HUGE_PAGE == 0
    raw[:] = 7
    assert np.all(raw == 7)


def test_a_full_pool_lets_go_of_smaller_blocks_before_a_mapping_of_its_own(pool):
    """Blocks below HUGE_PAGE are the allocator's again once dropped; a mapping of its own goes back to the system
    and would cost its page faults again: a full pool drops the smaller first, and a smaller block that would fit
    only if a mapping went is dropped itself."""
    huge, small = (records.HUGE_PAGE // 8,), BIG
    s = 8 * BIG[0] * BIG[1]
    pool.set_record_pool_limit(records.HUGE_PAGE + 2 * s)
    big = pool.record_array(huge)
    where = _address(big)
    a, b = pool.record_array(small), pool.record_array(small)
    del a, b, big
    gc.collect()
    assert pool.record_pool_bytes() == records.HUGE_PAGE + 2 * s          # all three fit
    c, d, e = (pool.record_array(small) for _ in range(3))                 # the two small blocks, and a fresh one
    del c, d, e
    gc.collect()                                  # three small blocks back: one is let go, the mapping kept
    assert pool.record_pool_bytes() == records.HUGE_PAGE + 2 * s
    pool.set_record_pool_limit(records.HUGE_PAGE + s + s // 2)   # lowering the limit drops a small one
    assert pool.record_pool_bytes() == records.HUGE_PAGE + s
    larger = pool.record_array((BIG[0], 2 * BIG[1]))              # 2 s: fits only if the mapping went
    del larger
    gc.collect()
    assert pool.record_pool_bytes() == records.HUGE_PAGE + s     # dropped itself; the small one kept too
    again = pool.record_array(huge)
    assert _address(again) == where and pool.record_pool_bytes() == s


def test_of_the_larger_sizes_a_full_pool_drops_the_one_asked_for_longest_ago(pool):
    """A finished study's mapping goes before those of the study that is running, though the running study's size
    holds more of the pool."""
    H = records.HUGE_PAGE
    old_size, new_size = (H // 8,), (H // 8 + 64,)                # H and H + 512 bytes
    pool.set_record_pool_limit(4 * H + 2048)
    stale = pool.record_array(old_size)                          # the finished study's block
    del stale
    gc.collect()
    for _ in range(2):                                           # the running study's three, taken again
        running = [pool.record_array(new_size) for _ in range(3)]
        del running
        gc.collect()
    assert pool.record_pool_bytes() == H + 3 * (H + 512)
    running = [pool.record_array(new_size) for _ in range(4)]    # a fourth block of its size
    del running
    gc.collect()                                                 # all back: the stale block is the one dropped
    assert pool.record_pool_bytes() == 4 * (H + 512)


def _forked_child(queue):
    block = records.record_array(BIG)                # the lock the parent's thread holds is not this child's
    where = _address(block)
    del block
    gc.collect()
    queue.put((records.record_pool_bytes(), _address(records.record_array(BIG)) == where))


@pytest.mark.skipif(not hasattr(os, "fork"), reason="no fork here")
def test_a_child_forked_while_another_thread_holds_the_pool_s_lock_has_a_pool_of_its_own(pool):
    kept = pool.record_array(BIG)
    del kept
    gc.collect()                                      # the parent's pool holds a block
    with held_by_another_thread(records._POOL.lock):
        assert forked_answer(_forked_child, timeout=20) == (8 * BIG[0] * BIG[1], True)   # its own pool, its block
    assert pool.record_pool_bytes() == 8 * BIG[0] * BIG[1]            # the parent's pool as it was


def test_a_larger_block_given_back_after_its_study_ended_goes_itself(pool):
    """The recency rule holds for the block coming back too: a finished study's mapping, dropped by its user after
    the running study's came back, does not push one of those out (nor does lowering the limit keep it)."""
    H = records.HUGE_PAGE
    old_size, new_size = (H // 8,), (H // 8 + 64,)
    pool.set_record_pool_limit(2 * (H + 512) + 100)
    stale = pool.record_array(old_size)                          # a result of the finished study, still held
    for _ in range(3):
        running = [pool.record_array(new_size) for _ in range(2)]
        del running
        gc.collect()
    assert pool.record_pool_bytes() == 2 * (H + 512)
    del stale
    gc.collect()                                                 # back last, asked for first: it goes itself
    assert pool.record_pool_bytes() == 2 * (H + 512)
    pool.set_record_pool_limit(4 * H)
    stale = pool.record_array(old_size)                          # the old size asked for once more, then the
    running = [pool.record_array(new_size) for _ in range(2)]    # running study's since
    del running
    gc.collect()
    del stale
    gc.collect()                                                 # room for all three; the old size's last in order
    assert pool.record_pool_bytes() == 2 * (H + 512) + H
    pool.set_record_pool_limit(2 * (H + 512) + 100)              # lowering the limit drops it, whatever the order
    assert pool.record_pool_bytes() == 2 * (H + 512)
    running = [pool.record_array(new_size) for _ in range(2)]
    assert pool.record_pool_bytes() == 0


def test_the_pool_forgets_the_sizes_of_a_study_of_many(pool):
    """A study whose record size changes run by run (a sweep over t_end) leaves the pool a bounded memory of sizes."""
    pool.set_record_pool_limit(10 * (MIN + 16000))              # the pool keeps a dozen blocks or so
    for k in range(2000):
        block = pool.record_array((MIN // 8 + k,))
        del block
    assert len(records._POOL.free) < 20                          # so that the bound below means something
    assert len(records._POOL.taken) <= 4 * len(records._POOL.free) + 256
