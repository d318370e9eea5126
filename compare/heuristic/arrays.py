"""The few array operations the shading kernels need, for numpy and for Dr.Jit (LLVM) arrays.

The lighting, fog and interpolation kernels are written once, on 3-vectors stored as tuples of
three 1-D arrays, and run on numpy arrays (reference path, any dtype) or on Dr.Jit LLVM arrays
(fused, multi-threaded kernels: the fast path). :func:`ops_for` picks the namespace from the
array type; nothing is global.
"""

from __future__ import annotations

import numpy as np

#: log2 of float64's smallest normal number: a power x^y with y·log2 x below it is below
#: 2^−1022, flushed to 0 (Dr.Jit flushes subnormals anyway; float32 underflows long before).
EXP2_UNDERFLOW = -1022.0


class NumpyOps:
    """numpy implementations."""

    @staticmethod
    def where(c, a, b):
        return np.where(c, a, b)

    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)
    rint = staticmethod(np.rint)           # round half to even, as the rasterizer's snapping
    sqrt = staticmethod(np.sqrt)
    exp = staticmethod(np.exp)
    abs = staticmethod(np.abs)

    @staticmethod
    def power(x, y):
        """x^y for x >= 0 with 0^0 = 1 and 0^y = 0 (y > 0), as np.power."""
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return np.power(x, y)

    @staticmethod
    def divide(a, b):
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            return a / b

    @staticmethod
    def multiply(a, b):
        with np.errstate(invalid="ignore", over="ignore"):
            return a * b

    @staticmethod
    def full_like(x, v):
        return np.full_like(x, v)


class DrJitOps:
    """Dr.Jit implementations (lazy: operations are traced and fused into one kernel)."""

    def __init__(self):
        import drjit as dr
        self.dr = dr

    def where(self, c, a, b):
        return self.dr.select(c, a, b)

    def maximum(self, a, b):
        return self.dr.maximum(a, b)

    def minimum(self, a, b):
        return self.dr.minimum(a, b)

    def rint(self, x):
        return self.dr.round(x)              # LLVM roundeven: the snapping of fast.py's visibility

    def sqrt(self, x):
        return self.dr.sqrt(x)

    def exp(self, x):
        return self.dr.exp(x)

    def abs(self, x):
        return self.dr.abs(x)

    def power(self, x, y):
        """x^y for x >= 0, computed as exp2(y·log2 x) with 0^0 = 1 and 0^y = 0 made explicit.

        Exponents t = y·log2 x below :data:`EXP2_UNDERFLOW` give 0 without calling ``exp2``:
        Dr.Jit 1.5's LLVM float64 ``exp2`` returns −inf for t in (−1024, −1023.5] (docs/stability.md
        §"Upstream defects"), and a true result there is a float64 subnormal (< 2^−1022) that
        no colour can show. float32 ``exp2`` already returns 0 there.
        """
        dr = self.dr
        t = y * dr.log2(dr.select(x > 0, x, 1.0))
        pos = dr.select(t < EXP2_UNDERFLOW, 0.0, dr.exp2(t))
        return dr.select(x > 0, pos, dr.select(y == 0, 1.0, 0.0))

    def divide(self, a, b):
        return a / b

    def multiply(self, a, b):
        return a * b

    def full_like(self, x, v):
        return self.dr.full(type(x), v, self.dr.width(x))


_NUMPY = NumpyOps()


def ops_for(x):
    """The operation namespace for array ``x`` (numpy array, numpy scalar or Dr.Jit array)."""
    if isinstance(x, (np.ndarray, np.generic, float, int)):
        return _NUMPY
    return DrJitOps()
