"""Numpy buffers that Dr.Jit reads without compiling a kernel per call."""

from __future__ import annotations

import numpy as np

#: Bytes of the boundary every buffer starts on (a cache line; the widest vector load).
ALIGNMENT = 64


def aligned_copy(a, dtype) -> np.ndarray:
    """A contiguous 1-D copy of ``a`` as ``dtype`` starting on a 64-byte boundary.

    Dr.Jit reads numpy memory in place and specialises a kernel's loads on the pointer's
    alignment, so an unaligned buffer gives a different kernel (and a fresh LLVM compile: ~50 ms
    for the heuristic's pixel kernel, 2–3 s for a path tracer) on every call whose buffer happens
    to start elsewhere.
    """
    a = np.asarray(a, dtype=dtype).reshape(-1)
    item = np.dtype(dtype).itemsize
    buf = np.empty(a.size + ALIGNMENT // item, dtype=dtype)
    off = (-buf.ctypes.data % ALIGNMENT) // item
    out = buf[off:off + a.size]
    out[...] = a
    return out
