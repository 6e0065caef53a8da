"""Warm memory for the compiled loops' records: a block is handed out again once no array of it is left.

A run that records every output at every step writes 1.6 MB (the 7-DOF vehicle, 3 s at 1 ms), and
memory the process has given back to the system costs a page fault per 4 KB when it is touched again:
5 us each on the 2-core machine this was measured on (1.2 ms per MB, about the time the batch kernel
takes to compute the run). glibc gives a freed block back or keeps it by heuristics (the thread
that freed it, the sizes around it), so a loop of batches paid it some rounds and not others. The
pool keeps freed record blocks, up to :func:`record_pool_limit` bytes (by default 512 MiB, or a
sixteenth of the memory the process may use), and hands them out again;
:func:`release_record_memory` empties it, ``set_record_pool_limit(0)`` turns it off.

A block is handed out as an ndarray whose memory the pool owns; the block returns to the pool when
that array and every view of it are gone (cffi calls the pool when the last reference dies), never
before. Its content is what the last run left: the loops write every row they report.

Where the system has huge pages (Linux), a block of :data:`HUGE_PAGE` or more is a private mapping of its
own, advised to Linux as huge-page memory and starting on a huge page (:func:`aligned_bytes`): the batch
kernel writes a block of eight runs' records (13 MB for the run above), a cache line every few nanoseconds,
and on 4 KB pages it enters a new page every step or two (the cost is the pages', not the stores': the same
streaming stores into four rows' memory, over and over, took 7 % less time than into the record). On the
2-core AMD host, against the arrays of numpy's memory (which numpy advises as huge pages from 4 MB, so only
a block's largest array was in them, in part), the kernel's C time for vehicles 1 and 5 was 5 % less: old
over new 1.054, the median of 16 paired sets of batches from the pool (0.91x-1.13x). The scalar loop, which
writes its record at a third of the kernel's rate, gained nothing. :func:`record_arrays` puts a record's
arrays side by side in one block, so that all of them are in huge pages. A full pool lets go of its blocks
below HUGE_PAGE first, then of the larger size asked for longest ago: a mapping of its own, once given back,
costs its page faults again, while a smaller block is the allocator's again, which may keep it warm by its
own rules (above).
"""

from __future__ import annotations

import math
import mmap
import os
import threading

import numpy as np

from ..errors import ParameterError

__all__ = ["ALIGNMENT", "HUGE_PAGE", "aligned_bytes", "record_array", "record_arrays", "record_pool_limit",
           "set_record_pool_limit", "release_record_memory", "record_pool_bytes", "MIN_POOLED_BYTES"]

#: Arrays smaller than this come from numpy directly (the allocator keeps such memory warm itself).
MIN_POOLED_BYTES = 64 * 1024


def _default_limit() -> int:
    """512 MiB, or a sixteenth of the memory the process may use (the machine's, or its cgroup's limit) where
    that is less."""
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        memory = 8 * 1024 ** 3
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as f:
                text = f.read().strip()
        except OSError:
            continue
        if text.isdigit():
            memory = min(memory, int(text))
    return min(512 * 1024 ** 2, memory // 16)


class _Pool:
    """Free record blocks by size; the blocks handed out are the pool's until cffi reports them free.

    A block may come back from inside the pool's own work (a garbage collection that frees a result while
    the pool is being changed, in the same thread): it is then kept aside and filed by the outer call, so
    that the free lists are never changed while they are being read.
    """

    def __init__(self, limit: int):
        self.limit = limit
        self.free = {}                 # nbytes -> list of free blocks (uint8 ndarrays), oldest first
        self.held = 0                  # bytes of the free blocks
        self.lock = threading.RLock()  # re-entrant: a release may run inside take (a garbage collection)
        self.busy = False              # the lock's holder is changing the free lists
        self.pending = []              # blocks given back meanwhile
        self.taken = {}                # nbytes -> when a block of that size was last asked for (a count of takes)
        self.takes = 0
        self._ffi = None

    def ffi(self):
        if self._ffi is None:
            import cffi
            self._ffi = cffi.FFI()
        return self._ffi

    def take(self, nbytes: int) -> np.ndarray:
        with self.lock:
            self.takes += 1
            self.taken[nbytes] = self.takes
            if len(self.taken) > 4 * len(self.free) + 256:   # a study of many sizes: only the recent ones matter
                recent = sorted(self.taken, key=self.taken.__getitem__)[-256:]
                self.taken = {n: self.taken[n] for n in set(recent) | set(self.free)}
            if not self.busy:
                self.busy = True
                try:
                    self._file_pending()
                    blocks = self.free.get(nbytes)
                    if blocks:
                        self.held -= nbytes
                        block = blocks.pop()
                        if not blocks:
                            del self.free[nbytes]
                        return block
                finally:
                    self.busy = False
        return aligned_bytes(nbytes)

    def give_back(self, block: np.ndarray) -> None:
        with self.lock:
            if self.busy:                          # from inside take or give_back: filed by that call
                self.pending.append(block)
                return
            self.busy = True
            try:
                self.pending.append(block)
                self._file_pending()
            finally:
                self.busy = False

    def _file_pending(self) -> None:
        """File the blocks given back, dropping blocks beyond the limit: of the sizes below :data:`HUGE_PAGE` first
        (the oldest of the fullest size), then of the larger sizes the one asked for longest ago. A block given back
        that fits only if blocks that go after it went (a smaller one, if larger ones; a larger one, if sizes asked
        for since its own was) is dropped itself. Where the system has huge pages, a larger block is a mapping of
        its own (:func:`aligned_bytes`), which a study reuses batch after batch and which costs its page faults
        again once it has gone back to the system; a smaller one is the allocator's again, which may keep it."""
        while self.pending:
            block = self.pending.pop()
            nbytes = block.nbytes
            if nbytes > self.limit:
                continue
            # the room that letting go of the blocks that go before this one would make: it goes itself if not enough
            if nbytes < HUGE_PAGE:
                spare = sum(n * len(blocks) for n, blocks in self.free.items() if n < HUGE_PAGE)
            else:
                mine = self.taken.get(nbytes, 0)
                spare = sum(n * len(blocks) for n, blocks in self.free.items()
                            if n < HUGE_PAGE or self.taken.get(n, 0) <= mine)
            if self.held - spare + nbytes > self.limit:
                continue
            while self.held + nbytes > self.limit:
                small = [n for n in self.free if n < HUGE_PAGE]
                size = (max(small, key=lambda n: n * len(self.free[n])) if small
                        else min(self.free, key=lambda n: self.taken.get(n, 0)))
                self.free[size].pop(0)
                if not self.free[size]:
                    del self.free[size]
                self.held -= size
            self.free.setdefault(nbytes, []).append(block)
            self.held += nbytes

    def clear(self) -> list:
        """Empty the pool; its former blocks."""
        with self.lock:
            self.busy = True                # a block given back meanwhile (a garbage collection) waits in pending
            try:
                kept = [b for blocks in self.free.values() for b in blocks]
                self.free, self.held = {}, 0
                while self.pending:
                    kept.append(self.pending.pop())
            finally:
                self.busy = False
            return kept


_POOL = _Pool(_default_limit())


def _reset_after_fork() -> None:
    """In a forked child: another thread of the parent may have held the pool's lock, or been changing its lists.
    The child's pool starts empty (the parent's free blocks are the child's copies, freed with the lists)."""
    _POOL.lock, _POOL.busy = threading.RLock(), False
    _POOL.free, _POOL.held, _POOL.pending = {}, 0, []


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_reset_after_fork)

#: The alignment of a pooled block, bytes: a cache line, and the widest vector the batch kernel stores (it
#: writes a record row with streaming stores where the row starts a cache line).
ALIGNMENT = 64


#: The huge page of Linux's transparent huge pages on x86-64 (and arm64's with 4 KB pages), bytes: where the
#: system has them, a block this large or larger is mapped on its own, advised as huge-page memory and starts
#: on such a page.
HUGE_PAGE = 2 * 1024 * 1024
_HUGE = all(hasattr(mmap, name) for name in ("MADV_HUGEPAGE", "MAP_PRIVATE", "MAP_ANONYMOUS"))


def _huge_bytes(nbytes: int):
    """``nbytes`` of a private anonymous mapping, from a :data:`HUGE_PAGE` boundary, its whole huge pages advised
    as huge-page memory (the pages before the boundary are never touched, and the last part page stays small
    pages, so that the memory used is what is written); ``None`` where the mapping is refused."""
    try:
        region = mmap.mmap(-1, nbytes + HUGE_PAGE, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    except (OSError, ValueError, OverflowError):
        return None
    raw = np.frombuffer(region, dtype=np.uint8)    # the mapping lives as long as a view of it does
    start = -raw.ctypes.data % HUGE_PAGE
    try:
        region.madvise(mmap.MADV_HUGEPAGE, start, nbytes - nbytes % HUGE_PAGE)
    except (OSError, ValueError):      # a kernel without transparent huge pages: small pages, as numpy's
        pass
    return raw[start:start + nbytes]


def aligned_bytes(nbytes: int) -> np.ndarray:
    """An uninitialised uint8 array of ``nbytes`` whose data starts on an :data:`ALIGNMENT`-byte boundary (on a
    :data:`HUGE_PAGE` in memory advised as huge pages, where it is that large and the system has them)."""
    if _HUGE and nbytes >= HUGE_PAGE:
        raw = _huge_bytes(nbytes)
        if raw is not None:
            return raw
    raw = np.empty(nbytes + ALIGNMENT, dtype=np.uint8)
    start = -raw.ctypes.data % ALIGNMENT
    return raw[start:start + nbytes]


def _shape(shape) -> tuple:
    return (int(shape),) if isinstance(shape, (int, np.integer)) else tuple(int(n) for n in shape)


def record_arrays(shapes) -> list:
    """Uninitialised float64 arrays of ``shapes`` for one record.

    Parameters
    ----------
    shapes : sequence of int or tuple of int

    Returns
    -------
    list of ndarray
        C-contiguous, writable. Together at least :data:`MIN_POOLED_BYTES` (and the pool on): side by side in
        one block of the pool, each from an :data:`ALIGNMENT` boundary, the first from a :data:`HUGE_PAGE` where
        the block is that large and the system has huge pages (:func:`aligned_bytes`). The block returns to the
        pool when every one of the arrays and every view of them are gone: a view of one keeps all of them.
        Smaller, or with the pool off: numpy's arrays, one each.
    """
    shapes = [_shape(shape) for shape in shapes]
    sizes = [8 * math.prod(shape) for shape in shapes]
    offsets, nbytes = [], 0
    for size in sizes:
        start = -(-nbytes // ALIGNMENT) * ALIGNMENT
        offsets.append(start)
        nbytes = start + size
    if nbytes < MIN_POOLED_BYTES or _POOL.limit <= 0:
        return [np.empty(shape) for shape in shapes]
    block = _POOL.take(nbytes)
    ffi = _POOL.ffi()
    owner = ffi.gc(ffi.from_buffer("char[]", block), lambda _, block=block, pool=_POOL: pool.give_back(block),
                   nbytes)
    whole = np.frombuffer(ffi.buffer(owner, nbytes), dtype=np.uint8)
    return [whole[start:start + size].view(np.float64).reshape(shape)
            for start, size, shape in zip(offsets, sizes, shapes)]


def record_array(shape) -> np.ndarray:
    """An uninitialised float64 array of ``shape`` for a loop's record, from the pool when it is large.

    Its memory returns to the pool when it and every view of it are gone.
    """
    return record_arrays([shape])[0]


def record_pool_limit() -> int:
    """The most bytes of free record memory the pool keeps (0: none is kept)."""
    return _POOL.limit


def set_record_pool_limit(nbytes: int) -> None:
    """Keep at most ``nbytes`` of free record memory (0 keeps none: every record is fresh memory)."""
    if isinstance(nbytes, bool) or not isinstance(nbytes, (int, np.integer)) or nbytes < 0:
        raise ParameterError(f"the record pool's limit must be a whole number of bytes >= 0 (got {nbytes!r})")
    with _POOL.lock:
        _POOL.limit = int(nbytes)
        kept = _POOL.clear()
    for block in kept:
        _POOL.give_back(block)


def release_record_memory() -> None:
    """Drop every free record block (the memory of results still held is untouched)."""
    _POOL.clear()


def record_pool_bytes() -> int:
    """Bytes of free record memory the pool holds now."""
    return _POOL.held
