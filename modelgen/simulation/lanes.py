"""The batch kernel of the generated C: fixed-step runs of one model integrated in lock-step, LANES at a time.

``<model>_simulate_lanes`` (``templates/lanes.c.j2``) integrates :data:`LANES` closed-loop systems with
one operation per step for all of them, vectorised across the lanes (AVX-512, AVX2 or the baseline,
whichever the machine has). Each lane computes what the scalar loop computes for that run, operation
for operation, with the same sine and cosine (the generated code's own, within 2 ulp of the exact
value): lane by lane the results are :meth:`CompiledModel.run_loop`'s, bit for bit. A lane whose sine
or cosine argument leaves the kernel's range (where the scalar code takes libm's) is run again by the
scalar loop.

One Python call (:func:`run_lanes`) takes up to :data:`MAX_BLOCKS` such blocks: ``<model>_simulate_blocks``
runs them one after the other without the GIL, so that packing the lanes, the step check and the call
itself are paid once for up to ``LANES * MAX_BLOCKS`` runs.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from ..codegen.constants import LANES, MAX_BLOCKS, STATUS
from ..errors import ParameterError, ShapeError
from .backends import _nonempty
from .interrupt import interruptible
from .methods import WITHIN, AdaptiveKuttaMerson, FixedStep, n_loop
from .problem import MAX_RECORD_BYTES
from .records import record_arrays

__all__ = ["LANES", "MAX_BLOCKS", "MIN_LANES", "call_sizes", "kernel_share", "ISAS", "best_isa", "lane_key", "lane_groups", "run_lanes"]

_OK, _RANGE, _GAVE_UP, _WITHIN = STATUS["ok"], STATUS["vector_range"], STATUS["bad_input"], STATUS["within"]
#: The fewest runs a kernel call is made for: every call computes all LANES lanes, at about a third of the
#: time of LANES scalar runs (benchmarks/README.md), so fewer runs than this are faster one by one.
MIN_LANES = 3
#: The instruction sets the kernel is compiled for, by the level the C numbers them with.
ISAS = {"baseline": 0, "avx2": 1, "avx512": 2}


def best_isa(backend) -> str:
    """The instruction set the kernel of ``backend`` (a compiled model) runs on this processor."""
    level = backend._f["lanes_isa"]()
    return next(name for name, code in ISAS.items() if code == level)


def lane_key(problem):
    """What runs must share to go through the kernel together (``None``: this run cannot).

    The kernel takes the fixed-step methods of the compiled backend with a road the C evaluates; the
    runs of one call share the model, method, time grid, recording, blow-up limit, recorded outputs,
    road kind and length, and controller sizes. Parameters, roads and controller matrices differ.
    """
    b = problem.model
    if getattr(b, "backend", None) != "c" or "simulate_lanes" not in getattr(b, "_f", {}):
        return None
    if not isinstance(problem.method, FixedStep) or isinstance(problem.method, AdaptiveKuttaMerson):
        return None
    if problem.road_kind is None:
        return None
    o = problem.options
    return (id(b), problem.method.code, problem.t_end, problem.dt, problem.n_steps, o["record_every"],
            o["blowup"], problem.out_index.tobytes(), problem.road_kind, problem.road_params.size,
            problem.M.shape, problem.Ac.shape, problem.y0.size)


def lane_groups(problems, per_call=LANES, threads=None) -> list:
    """The runs as kernel calls and single runs: lists of indices into ``problems``, the largest first (then in
    order of their first index), so that threads taking them in order end on the small ones.

    Runs of one :func:`lane_key` go together, up to ``per_call`` a call (at most ``LANES * MAX_BLOCKS``) and no
    more than ``MAX_RECORD_BYTES`` (a single run's limit) of record a call; a group of fewer than
    :data:`MIN_LANES` runs, a call's last block of fewer than :data:`MIN_LANES`, or a run the kernel cannot
    take, is split into single runs (the scalar loop's).

    With ``threads``, a group's calls shrink as its runs are used up (:func:`call_sizes`: guided
    scheduling): the first calls pay the Python around a call once for many runs, the last are a block
    each, so that threads taking the calls in order end together.
    """
    per_call = max(1, min(int(per_call), LANES * MAX_BLOCKS))
    groups, tasks, where = {}, [], {}
    for i, q in enumerate(problems):
        group = where.get(id(q), where)           # runs that share one Problem object (a batch's) share its group
        if group is where:
            key = lane_key(q)
            group = where[id(q)] = None if key is None else groups.setdefault(key, [])
        if group is None:
            tasks.append([i])
        else:
            group.append(i)
    for idx in groups.values():
        size = max(1, min(per_call, MAX_RECORD_BYTES // max(1, problems[idx[0]].record_bytes)))
        j = 0
        for n in call_sizes(len(idx), size, threads):
            part = idx[j:j + n]
            j += n
            n_kernel = kernel_share(len(part))
            tasks += ([part[:n_kernel]] if n_kernel else []) + [[i] for i in part[n_kernel:]]
    return sorted(tasks, key=lambda task: (-len(task), task[0]))    # the large first, across keys too


def call_sizes(n: int, most: int, threads=None) -> list:
    """The sizes of the calls that take ``n`` runs of one key, ``most`` at most a call.

    Without ``threads``, calls of ``most``. With them, guided self-scheduling in whole blocks: each call
    takes a ``threads``-th of the runs left (at least a block, at most ``most``), so a batch's calls get
    smaller towards its end and the threads, taking them in order, finish within about a block of each
    other instead of a whole call. The last call takes the rest (:func:`lane_groups` runs a last block of
    1 or 2 alone).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ParameterError(f"`n` must be a count of runs, 0 or more (got {n!r})")
    if isinstance(most, bool) or not isinstance(most, (int, np.integer)) or most < 1:
        raise ParameterError(f"`most` must be a positive number of runs a call (got {most!r})")
    n, most = int(n), int(most)
    most -= most % LANES if most > LANES else 0     # whole blocks: 20 would be 16, 17 not 16 and a run alone
    threads = 1 if threads is None else max(1, int(threads))
    if threads == 1 or most <= LANES:
        return [most] * (n // most) + ([n % most] if n % most else [])
    sizes, left = [], n
    while left > 0:
        size = min(left, most, max(LANES, (left // threads // LANES) * LANES))
        sizes.append(size)
        left -= size
    return sizes


def kernel_share(n: int) -> int:
    """How many of ``n`` runs of one key a kernel call takes: none below :data:`MIN_LANES`, else all but a last
    block of fewer than ``MIN_LANES`` (every block computes all LANES lanes: 1 or 2 runs cost less alone)."""
    if n < MIN_LANES:
        return 0
    spare = n % LANES if n > LANES else 0
    return n - spare if 0 < spare < MIN_LANES else n


def _lane_major(arrays, n_blocks) -> np.ndarray:
    """``(n_blocks, ..., LANES)`` C-contiguous: entry k of lane l of block b at ``[(b * size + k) * LANES + l]``,
    from ``n_blocks * LANES`` arrays of one shape."""
    first = arrays[0]
    shape = (n_blocks,) + np.shape(first) + (LANES,)
    if all(a is first for a in arrays):                          # one controller for every lane: no stacking
        flat = np.asarray(first, dtype=np.float64).reshape(1, -1, 1)
        return np.ascontiguousarray(np.broadcast_to(flat, (n_blocks, flat.shape[1], LANES))).reshape(shape)
    stacked = np.array(arrays, dtype=np.float64).reshape(n_blocks, LANES, -1)
    return np.ascontiguousarray(stacked.transpose(0, 2, 1)).reshape(shape)


def run_lanes(problems, stop=None, isa=None) -> list:
    """Run up to ``LANES * MAX_BLOCKS`` problems of one :func:`lane_key` through the kernel, in one call.

    Parameters
    ----------
    problems : list of Problem
        1 to ``LANES * MAX_BLOCKS`` problems with one ``lane_key``, integrated in blocks of :data:`LANES`
        (the last block takes the rest). The step's stability is checked for each, as the scalar path
        does; a run it refuses gets its ParameterError, and the others run.
    stop : ndarray of int32 (1,), optional
        Set nonzero to stop the call (Ctrl-C of a batch).
    isa : {None, "baseline", "avx2", "avx512"}
        The kernel's instruction set: by default the best the processor has (:func:`best_isa`).

    Returns
    -------
    list
        Per problem, its :class:`SimulationResult`, or the exception its run raised (the
        :class:`SimulationError` of a blow-up, as the scalar path raises it).
    """
    k = len(problems)
    keys = {lane_key(q) for q in problems}
    if not 1 <= k <= LANES * MAX_BLOCKS or len(keys) != 1 or None in keys:
        raise ShapeError(f"run_lanes takes 1 to {LANES * MAX_BLOCKS} problems that share a lane_key (got {k}, "
                         f"{len(keys)} distinct keys)")
    b = problems[0].model
    if isa is not None:
        if isa not in ISAS:
            raise ParameterError(f"`isa` must be one of {', '.join(map(repr, ISAS))} (got {isa!r})")
        if ISAS[isa] > ISAS[best_isa(b)]:
            raise ParameterError(f"`isa` = {isa!r}: this processor runs {best_isa(b)!r} at most")
    return _run_grouped(problems, stop, isa)


def _run_grouped(problems, stop=None, isa=None) -> list:
    """:func:`run_lanes` without its checks, for a task of :func:`lane_groups` (1 to ``LANES * MAX_BLOCKS``
    problems of one :func:`lane_key`, ``isa`` None or one the processor runs): a batch's and a sweep's calls,
    whose runs were grouped by their keys just before (computing them again was 1 us a run)."""
    k = len(problems)
    # the step's stability, as the scalar path checks it (the lanes' loop matrices from one C call): a refused
    # run gets its error, the rest run
    keep = []
    built = _system(problems, isa, keep)
    checked = {lane: exc for lane, exc in enumerate(problems[0].method.check_steps(problems, _loop_eigenvalues(
        problems, *built))) if exc is not None}
    if not checked:
        return _kernel(problems, stop, isa, (*built, keep))
    running = [q for lane, q in enumerate(problems) if lane not in checked]
    if not running:
        return [checked[lane] for lane in range(k)]
    n_kernel = kernel_share(len(running))       # a last block of 1 or 2 runs runs them alone, as lane_groups does
    ran = _kernel(running[:n_kernel], stop, isa) if n_kernel else []
    for q in running[n_kernel:]:
        try:
            ran.append(q.method.run(q, stop))
        except Exception as exc:
            ran.append(exc.with_traceback(None))
    ran = iter(ran)
    return [checked[lane] if lane in checked else next(ran) for lane in range(k)]


def _loop_eigenvalues(problems, sys_, y0, n_blocks) -> list:
    """The eigenvalues of each run's loop matrix (``FixedStep._eigenvalues``), all from one C call that holds no
    GIL: one complex array, a row per run, when every run's was computed; else a list whose entry is
    :data:`~modelgen.simulation.methods.WITHIN` where the run's spectral bound put every mode in the method's
    stable half-disk (nothing computed), ``None`` where the C's QR iteration gave up (numpy's are taken for
    that run), and the run's exception where its C call failed otherwise."""
    first = problems[0]
    b = first.model
    n, k = n_loop(first), len(problems)
    rows = n_blocks * LANES                   # run i is row i: blocks are full but the last
    re, im = np.zeros((rows, max(n, 1))), np.zeros((rows, max(n, 1)))   # (rows the C leaves: no garbage NaN)
    lane_codes = np.zeros(rows, dtype=np.int32)
    block_codes = np.zeros(n_blocks, dtype=np.int32)
    ffi = b._ffi
    code = b._f["loop_eigenvalues_blocks"](sys_, y0, first.y0.size, ffi.from_buffer("double[]", re),
                                           ffi.from_buffer("double[]", im), n, first.method.spectral_bound(first),
                                           ffi.from_buffer("int32_t[]", lane_codes), n_blocks,
                                           ffi.from_buffer("int32_t[]", block_codes))
    if code != _OK:
        b.failure(first, code, 0.0, -1, 0.0)
    if (block_codes == _OK).all():
        codes = lane_codes[:k]
        if (codes == _WITHIN).all():          # every run's spectral bound within: nothing computed, nothing to check
            return [WITHIN] * k
    else:                                     # a refused block's code for each of its lanes
        codes = np.where(np.repeat(block_codes != _OK, LANES), np.repeat(block_codes, LANES), lane_codes)[:k]
    lam = (re.ravel()[:rows * n] + 1j * im.ravel()[:rows * n]).reshape(rows, n)[:k]
    if (codes == _OK).all():                  # every lane's computed: a row each
        return lam
    out = []
    for i in range(k):
        if codes[i] == _OK:
            out.append(lam[i])
        elif codes[i] == _WITHIN:
            out.append(WITHIN)
        elif codes[i] == _GAVE_UP and block_codes[i // LANES] == _OK:
            out.append(None)
        else:
            try:
                b.failure(problems[i], int(codes[i]), 0.0, -1, 0.0)
            except Exception as exc:          # that run's error alone, as the scalar check would give it
                out.append(exc.with_traceback(None))   # no frame of this call kept alive by it
    return out


def _pointer(ffi, keep, arr, kind="double"):
    """A read-only C pointer to ``arr`` (at least one element), the array kept alive in ``keep``."""
    arr = _nonempty(arr)
    keep.append(arr)
    return ffi.from_buffer(f"{kind}[]", arr, require_writable=False)


def _system(problems, isa, keep):
    """The kernel's ``<model>_lanes`` structs, a block of up to LANES problems of one key each; their ``y0``
    (blocks * LANES, n); and the number of blocks.

    Each packed array is one buffer for every block (block j's part at ``j`` times a block's size), and the
    blocks' structs are copies of the first one's sizes with their own pointers and live lanes: the blocks
    share their sizes (one :func:`lane_key`), which ``<model>_lanes_sizes_ok`` checks once, here, and
    ``<model>_simulate_lanes`` again for every block.
    """
    k = len(problems)
    n_blocks = -(-k // LANES)
    first = problems[0]
    b = first.model
    ffi, f = b._ffi, b._f
    padded = list(problems) + [problems[-1]] * (n_blocks * LANES - k)   # spare lanes repeat the last run
    sys_ = ffi.new(f"{b.name}_lanes[]", n_blocks)
    s = sys_[0]
    s.lanes, s.n_live = LANES, min(LANES, k)
    s.isa = -1 if isa is None else ISAS[isa]
    s.n_p, s.road_kind, s.n_road = first.p.size, first.road_kind, first.road_params.size
    s.ny, s.nc = first.M.shape[0], first.Ac.shape[0]
    bases = []
    for name, field in (("p", "p"), ("road", "road_params"), ("M", "M"), ("Dc", "Dc"), ("Ac", "Ac"), ("Bc", "Bc"),
                        ("Cc", "Cc")):
        a = getattr(first, field)
        if a.size:
            packed = _lane_major([getattr(q, field) for q in padded], n_blocks)
            base, size = _pointer(ffi, keep, packed.reshape(-1)), packed[0].size
        else:                                   # empty in every run (one lane_key): a valid pointer, nothing packed
            base, size = _pointer(ffi, keep, a), 0
        setattr(s, name, base)
        bases.append((name, base, size))
        if name not in ("p", "road"):
            setattr(s, f"{name}_rows", a.shape[0])
            setattr(s, f"{name}_cols", a.shape[1])
    if not f["lanes_sizes_ok"](sys_):
        raise ShapeError(f"{b.name}: the controllers' matrices do not fit the model's batch kernel "
                         f"(M {first.M.shape}, Ac {first.Ac.shape}, p {first.p.shape})")
    for j in range(1, n_blocks):
        sys_[j] = s
        block = sys_ + j
        block.n_live = min(LANES, k - j * LANES)
        for name, base, size in bases:
            setattr(block, name, base + j * size)
    states = [q.y0 for q in padded]
    if all(y0 is states[0] for y0 in states):     # one initial state for every run (a batch's shared problem)
        y0 = np.ascontiguousarray(np.broadcast_to(states[0], (len(states), states[0].size)))
    else:
        y0 = np.array(states, dtype=np.float64)
    return sys_, _pointer(ffi, keep, y0), n_blocks


def _prepared_call(problems, stop, isa, built=None):
    """The kernel call of :func:`_kernel`, ready to make: ``(call, flag, blocks, status, codes)``.

    ``call()`` runs every block of ``problems`` (checked, one :func:`lane_key`) without the GIL and returns the
    call's code; ``flag`` is the stop flag it polls (``stop``, or one of its own); ``blocks`` each block's four
    record arrays (:func:`~modelgen.simulation.records.record_arrays`), ``status`` the runs' status structs and
    ``codes`` the blocks' codes, which it fills. ``call`` keeps alive every buffer its pointers point into.
    """
    k = len(problems)
    first = problems[0]
    b = first.model
    ffi, f = b._ffi, b._f
    if built is None:
        keep = []
        sys_, y0, n_blocks = _system(problems, isa, keep)
    else:
        sys_, y0, n_blocks, keep = built
    o = first.options
    opt = ffi.new(f"{b.name}_options *")
    opt.method, opt.t_end, opt.dt, opt.n_steps = first.method.code, first.t_end, first.dt, first.n_steps
    opt.record_every, opt.max_steps, opt.blowup = o["record_every"], o["max_steps"], o["blowup"]
    opt.rtol, opt.atol, opt.h_min = 1e-6, 1e-9, 0.0
    opt.n_y0 = first.y0.size
    flag = np.zeros(1, dtype=np.int32) if stop is None else stop
    keep.append(flag)
    opt.stop = ffi.from_buffer("int32_t[]", flag, require_writable=False)
    n, n_rec, n_out, n_u = first.y0.size, first.n_records, first.out_index.size, b.n_u
    out_index = _pointer(ffi, keep, first.out_index.astype(np.int64), "int64_t")
    # lane-innermost, as the kernel holds them (a row is a copy); the filler lanes record nothing. A run's
    # result is a view of its lane: the runs of one block share these arrays.
    recs, blocks = ffi.new(f"{b.name}_record[]", n_blocks), []
    for j in range(n_blocks):
        live = min(LANES, k - j * LANES)
        arrays = record_arrays([n_rec, (n_rec, n, live), (n_rec, n_u, live), (n_rec, n_out, live)])
        blocks.append(arrays)
        bufs = [_nonempty(a) for a in arrays]
        keep.append(bufs)
        rec = recs + j
        rec.n_rec, rec.n_y, rec.n_u, rec.n_out, rec.n_lanes = n_rec, n, n_u, n_out, live
        rec.t, rec.y, rec.u, rec.out = (ffi.from_buffer("double[]", a) for a in bufs)
        rec.out_index = out_index
    st = ffi.new(f"{b.name}_status[]", n_blocks * LANES)
    codes = np.zeros(n_blocks, dtype=np.int32)
    codes_c = ffi.from_buffer("int32_t[]", codes)
    simulate_blocks = f["simulate_blocks"]
    call = lambda: simulate_blocks(sys_, opt, y0, n, recs, st, n_blocks, codes_c)
    call.keep = keep              # the arrays its structs point into (the structs are in its closure)
    return call, flag, blocks, st, codes


def _kernel(problems, stop, isa, built=None) -> list:
    """The kernel call for problems whose step is checked (results or exceptions, in order).

    ``built``: ``(structs, y0, n_blocks, keep)`` of :func:`_system` for these problems, when the caller made it.
    """
    k = len(problems)
    first = problems[0]
    b = first.model
    call, flag, blocks, st, codes = _prepared_call(problems, stop, isa, built)
    n_out = first.out_index.size
    start = time.perf_counter()
    if stop is None and threading.current_thread() is threading.main_thread():
        code = interruptible(call, flag)      # Ctrl-C sets the flag the C polls
    else:
        code = call()
    seconds = (time.perf_counter() - start) / k   # each run's share of the call
    if code != _OK:                       # refused before anything ran: the wrapper's bug or its sizes
        try:
            b.failure(first, code, 0.0, -1, 0.0)
        except Exception as exc:          # the same error for every run of the call
            return [exc.with_traceback(None)] * k
    # an error is kept without its traceback: its frames would hold this call's records (and the results
    # list) in a cycle until the garbage collector ran, and the record pool would not have them back
    results, ran_on, memo = [], isa or best_isa(b), {}
    for i, q in enumerate(problems):
        j, lane = divmod(i, LANES)
        s = st[i]
        if codes[j] != _OK:               # the block refused before it ran: the same error for its runs
            try:
                b.failure(q, int(codes[j]), 0.0, -1, 0.0)
            except Exception as exc:
                results.append(exc.with_traceback(None))
            continue
        if s.code == _RANGE:              # an angle beyond the kernel's sine: the scalar loop runs it
            try:
                results.append(q.method.run(q, stop))
            except Exception as exc:
                results.append(exc.with_traceback(None))
            continue
        if s.code != _OK:
            try:
                b.failure(q, s.code, s.bad_time, s.bad_index, s.bad_value)
            except BaseException as exc:
                results.append(exc.with_traceback(None))
            continue
        r = s.n_recorded
        t, y, u, out = blocks[j]
        outs = out[:r, :, lane] if n_out else np.empty((r, 0))
        results.append(b.result(q, t[:r], y[:r, :, lane], u[:r, :, lane], outs, steps=s.steps, nfev=s.rhs_evals,
                                seconds=seconds, lanes=min(LANES, k - j * LANES), lanes_isa=ran_on, memo=memo))
    return results
