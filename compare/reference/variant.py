"""Choose the Mitsuba variant: ``cuda_ad_spectral`` > ``llvm_ad_spectral`` > ``scalar_spectral``.

The JIT backends are probed in a **subprocess** (docs/mitsuba.md §7): with drjit 1.5.0 a
too-old LLVM either is refused cleanly (LLVM 14: ``has_backend`` is False) or aborts the whole
process on the first kernel (LLVM 15: ``LLVM ERROR: Cannot select: fminimum``, SIGABRT), which
no ``try`` can catch. The probe compiles one tiny kernel that uses ``dr.minimum`` with a private
kernel cache (so a cached kernel cannot hide a compile crash) and prints one JSON line per
backend as soon as it knows, so a crash in the LLVM step still leaves the CUDA answer.

The result is cached per process in a :class:`VariantSelector` object that the caller owns and
passes around (no module-level state); :func:`default_selector` returns the one owned by
:mod:`compare.reference`'s public entry point.
"""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass, field

from compare.core.errors import ReferenceUnavailableError, VariantWarning
from compare.core.llvm import FIX_HINT, MIN_LLVM_MAJOR, too_old

SPECTRAL_VARIANTS = ("cuda_ad_spectral", "llvm_ad_spectral", "scalar_spectral")

#: The probe script: each backend's verdict is printed (and flushed) before the next is tried.
PROBE_SCRIPT = f"MIN_LLVM_MAJOR = {MIN_LLVM_MAJOR}\n" + inspect.getsource(too_old) + r"""
import json, sys
import drjit as dr
def say(**kw):
    print(json.dumps(kw)); sys.stdout.flush()
try:
    import mitsuba as mi
    say(mitsuba=mi.__version__, variants=list(mi.variants()))
except Exception as e:
    say(mitsuba=None, error=repr(e))
try:
    ok = dr.has_backend(dr.JitBackend.CUDA)
    if ok:
        from drjit.cuda import Float
        x = dr.minimum(Float(1, 2, 3), Float(3, 2, 1)); dr.eval(x)
        ok = [float(v) for v in x] == [1.0, 2.0, 1.0]
        say(backend="cuda", ok=bool(ok))
    else:
        say(backend="cuda", ok=False, error="no CUDA GPU or driver")
except Exception as e:
    say(backend="cuda", ok=False, error=repr(e))
if not dr.has_backend(dr.JitBackend.LLVM):
    say(backend="llvm", ok=False, error="drjit found no usable LLVM (missing, or older than 15)")
    raise SystemExit(0)
ver = tuple(dr.detail.llvm_version())
say(backend="llvm_loaded", version=list(ver))
why = too_old(ver)
if why:
    say(backend="llvm", ok=False, version=list(ver), error=why)
    raise SystemExit(0)
from drjit.llvm import Float
x = dr.minimum(Float(1, 2, 3), Float(3, 2, 1)); dr.eval(x)
say(backend="llvm", ok=[float(v) for v in x] == [1.0, 2.0, 1.0], version=list(ver))
"""



@dataclass(frozen=True)
class ProbeResult:
    """What the subprocess probe found.

    Attributes
    ----------
    cuda, llvm
        Whether each JIT backend compiled and ran a kernel correctly.
    llvm_version
        The LLVM version drjit loaded (None if none loaded).
    mitsuba_version
        ``mitsuba.__version__`` in the probe (None if mitsuba failed to import).
    variants
        Mitsuba variants compiled into this build.
    detail
        Human-readable reason for each failure (``{"llvm": "..."}``), with the return code.
    """

    cuda: bool
    llvm: bool
    llvm_version: tuple[int, ...] | None
    mitsuba_version: str | None
    variants: tuple[str, ...]
    detail: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class VariantChoice:
    """The variant chosen, and why (``reason``); ``warning`` is set for a slow fallback."""

    variant: str
    reason: str
    warning: str | None
    probe: ProbeResult


def run_probe(env: dict[str, str] | None = None, timeout_s: float = 120.0) -> ProbeResult:
    """Probe the JIT backends in a subprocess (about 0.3–1 s).

    Parameters
    ----------
    env
        Environment of the probe (default: this process's). Tests pass a broken one, e.g.
        ``DRJIT_LIBLLVM_PATH=/nonexistent``, to simulate a machine without LLVM.
    timeout_s
        A hung probe counts as a failed one.
    """
    penv = dict(os.environ if env is None else env)
    cache = tempfile.mkdtemp(prefix="drjit_probe_")
    penv["DRJIT_CACHE_DIR"] = cache          # a cached kernel must not hide a compile crash
    detail: dict[str, str] = {}
    try:
        r = subprocess.run([sys.executable, "-c", PROBE_SCRIPT], env=penv, capture_output=True, check=False,
                           text=True, timeout=timeout_s)
        out, rc, err = r.stdout, r.returncode, r.stderr
    except subprocess.TimeoutExpired as exc:
        out = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        rc, err = None, f"probe timed out after {timeout_s:g} s"
    finally:
        import shutil
        shutil.rmtree(cache, ignore_errors=True)
    facts: dict = {}
    for line in out.splitlines():
        try:
            d = json.loads(line)
        except ValueError:
            continue
        if "backend" in d:
            facts[d["backend"]] = d
        else:
            facts.update(d)
    cuda = bool(facts.get("cuda", {}).get("ok", False))
    llvm = bool(facts.get("llvm", {}).get("ok", False))
    version = facts.get("llvm", facts.get("llvm_loaded", {})).get("version")
    for name in ("cuda", "llvm"):
        if not facts.get(name, {}).get("ok", False):
            why = facts.get(name, {}).get("error")
            if why is None:
                tail = (err or "").strip().splitlines()[-1:] or ["no output"]
                why = f"probe process ended with return code {rc} ({tail[0][:200]})"
            detail[name] = why
    return ProbeResult(cuda=cuda, llvm=llvm,
                       llvm_version=tuple(version) if version else None,
                       mitsuba_version=facts.get("mitsuba"),
                       variants=tuple(facts.get("variants", ())), detail=detail)


def choose_variant(probe: ProbeResult, prefer: str | None = None) -> VariantChoice:
    """Pick the fastest spectral variant the probe allows (pure function of the probe).

    ``prefer`` (one of :data:`SPECTRAL_VARIANTS`) forces a variant if it is usable.

    Raises
    ------
    ReferenceUnavailableError
        Mitsuba is missing, ``prefer`` is not usable, or no spectral variant is compiled in.
    """
    if probe.mitsuba_version is None:
        raise ReferenceUnavailableError(
            "Mitsuba 3 could not be imported; install it with `pip install mitsuba==3.9.1`")
    usable = {"cuda_ad_spectral": probe.cuda, "llvm_ad_spectral": probe.llvm,
              "scalar_spectral": True}
    usable = {k: v and k in probe.variants for k, v in usable.items()}
    if prefer is not None:
        if prefer not in SPECTRAL_VARIANTS:
            raise ReferenceUnavailableError(
                f"variant {prefer!r}: allowed {', '.join(SPECTRAL_VARIANTS)}")
        if not usable[prefer]:
            why = probe.detail.get(prefer.split("_")[0], "not compiled into this Mitsuba build")
            raise ReferenceUnavailableError(f"variant {prefer!r} is not usable here: {why}")
        return VariantChoice(prefer, "requested", None, probe)
    if usable["cuda_ad_spectral"]:
        return VariantChoice("cuda_ad_spectral", "a CUDA GPU ran the probe kernel", None, probe)
    if usable["llvm_ad_spectral"]:
        v = ".".join(map(str, probe.llvm_version or ()))
        return VariantChoice("llvm_ad_spectral", f"LLVM {v} ran the probe kernel; no CUDA GPU",
                             None, probe)
    if usable["scalar_spectral"]:
        why = probe.detail.get("llvm", "llvm_ad_spectral is not compiled into this build")
        msg = (f"Mitsuba reference falls back to scalar_spectral (about 3x slower, and the "
               f"spot light plugin runs in Python per sample) because the LLVM backend is "
               f"unusable: {why}. Fix: {FIX_HINT}.")
        return VariantChoice("scalar_spectral", f"LLVM unusable: {why}", msg, probe)
    raise ReferenceUnavailableError(
        f"no spectral Mitsuba variant is compiled in (have {', '.join(probe.variants)})")


class VariantSelector:
    """Runs the probe once and remembers the choice (one object per process or per test)."""

    def __init__(self, env: dict[str, str] | None = None, prefer: str | None = None):
        self._env = env
        self._prefer = prefer
        self._choice: VariantChoice | None = None

    def choice(self) -> VariantChoice:
        """The variant choice; warns with :class:`VariantWarning` on the first slow fallback."""
        if self._choice is None:
            prefer = self._prefer or os.environ.get("COMPARE_MITSUBA_VARIANT") or None
            self._choice = choose_variant(run_probe(self._env), prefer)
            if self._choice.warning:
                warnings.warn(self._choice.warning, VariantWarning, stacklevel=3)
        return self._choice
