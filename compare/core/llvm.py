"""The one rule for Dr.Jit's LLVM backend: which LLVM versions our kernels can run on.

drjit 1.5 needs LLVM >= 16. LLVM 14 is refused by Dr.Jit itself (``has_backend`` is False);
LLVM 15 loads but aborts the whole process on the first ``dr.minimum`` kernel (its code
generator cannot select ``llvm.minimum``: ``LLVM ERROR: Cannot select: fminimum``, SIGABRT), so
the version must be checked before any kernel runs. Both users read this module: the heuristic
renderer's Dr.Jit backend checks in process (:func:`drjit_llvm_usable`, version only, no
kernel), the reference's variant probe in a subprocess (:mod:`compare.reference.variant`, which
also runs one kernel).
"""

from __future__ import annotations

#: The oldest LLVM major version drjit 1.5 runs our kernels on.
MIN_LLVM_MAJOR = 16

#: How to fix a missing or too old LLVM (Debian/Ubuntu package names).
FIX_HINT = (f"install LLVM >= {MIN_LLVM_MAJOR} (Debian/Ubuntu: `apt-get install libllvm19`) or point "
            f"DRJIT_LIBLLVM_PATH at a libLLVM.so of version >= {MIN_LLVM_MAJOR}")


def too_old(version: tuple[int, ...] | list[int]) -> str | None:
    """Why LLVM ``version`` cannot be used (None when it can)."""
    if version[0] < MIN_LLVM_MAJOR:
        return (f"LLVM {version[0]} is too old for drjit 1.5 (needs >= {MIN_LLVM_MAJOR}; "
                "LLVM 15 aborts on llvm.minimum)")
    return None


def drjit_llvm_usable() -> tuple[bool, str]:
    """(True, "") if Dr.Jit's LLVM backend can run our kernels in this process, else (False, why).

    Checked without launching a kernel (the LLVM 15 abort happens at the first one).
    """
    try:
        import drjit as dr
        if not dr.has_backend(dr.JitBackend.LLVM):
            return False, "Dr.Jit found no usable LLVM"
        why = too_old(tuple(dr.detail.llvm_version()))
        if why:
            return False, why
        import drjit.llvm  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - any failure means no usable backend; the numpy path computes the same image
        return False, f"Dr.Jit unavailable ({exc})"
    return True, ""
