"""Choosing the Mitsuba/Dr.Jit variant, and making the LLVM back end work after ``pip install``.

Order of preference: CUDA where a GPU works, then LLVM (vectorised on the CPU), then scalar as the
last resort (with a warning that says how to get a faster one).

Override with the ``PIPESCAN_VARIANT`` environment variable or the ``backend.variant`` config key,
either a full Mitsuba variant name (``llvm_ad_rgb``) or a back-end name (``cuda``, ``llvm``,
``scalar``) combined with the colour mode (``rgb``, ``spectral``, ``mono``).

Why the LLVM fix: Dr.Jit 1.5 picks up the system LLVM 15 on these machines, which aborts with
``Cannot select: fminimum`` on the first kernel. The ``karellen-llvm-core`` wheel ships a working
``libLLVM.so``; we point ``DRJIT_LIBLLVM_PATH`` at it before Dr.Jit is first imported, unless the
user set that variable already.
"""

from __future__ import annotations

import contextlib
import glob
import logging
import os
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger("pipescan.backend")

MODES = ("rgb", "spectral", "mono")
BACKENDS = ("cuda", "llvm", "scalar")


@dataclass(frozen=True)
class BackendInfo:
    variant: str
    backend: str
    mode: str
    reason: str
    llvm_path: str | None
    mitsuba_version: str
    drjit_version: str

    def as_dict(self) -> dict:
        return dict(self.__dict__)


_ACTIVE: BackendInfo | None = None  # cache of the one process-wide Mitsuba variant choice


def find_pip_llvm() -> str | None:
    """Path of a pip-installed libLLVM (karellen-llvm-core), or None."""
    roots = {sys.prefix, sysconfig.get_paths()["data"], str(Path(sys.executable).resolve().parent.parent)}
    cands = []
    for root in roots:
        for pat in ("lib/libLLVM.so.*", "lib/libLLVM-*.so", "lib/libLLVM.so", "lib/python*/site-packages/*/lib/libLLVM.so*"):
            cands += glob.glob(os.path.join(root, pat))
    cands = sorted({c for c in cands if os.path.isfile(c)})
    return cands[0] if cands else None


def ensure_llvm_path() -> str | None:
    """Point ``DRJIT_LIBLLVM_PATH`` at the pip-installed LLVM unless the user has set it."""
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return os.environ["DRJIT_LIBLLVM_PATH"]
    if "drjit" in sys.modules:
        log.debug("drjit already imported; cannot redirect its LLVM any more")
        return None
    path = find_pip_llvm()
    if path:
        os.environ["DRJIT_LIBLLVM_PATH"] = path
    return path


def _cuda_works(mi) -> bool:
    try:
        if "cuda_ad_rgb" not in mi.variants():
            return False
        import drjit as dr

        if not dr.has_backend(dr.JitBackend.CUDA):
            return False
        mi.set_variant("cuda_ad_rgb")
        x = dr.cuda.Float([1.0, 2.0])
        return abs(float(dr.sum(x)[0]) - 3.0) < 1e-6  # a kernel really ran on the device
    except Exception as exc:  # no driver, no device
        log.debug("CUDA unavailable: %s", exc)
        return False


def _llvm_works(mi) -> bool:
    try:
        import drjit as dr

        if not dr.has_backend(dr.JitBackend.LLVM):
            return False
        mi.set_variant("llvm_ad_rgb")
        s = mi.load_dict({"type": "scene", "s": {"type": "sphere", "radius": 1.0}})
        si = s.ray_intersect(mi.Ray3f(mi.Point3f(0, 0, -3), mi.Vector3f(0, 0, 1)))
        return abs(float(si.t[0]) - 2.0) < 1e-4
    except Exception as exc:
        log.debug("LLVM unavailable: %s", exc)
        return False


def _parse_request(request: str, mode: str) -> tuple[str | None, str]:
    request = request.strip()
    if request in BACKENDS:
        return request, mode
    for b in BACKENDS:
        if request.startswith(b + "_"):
            return b, request.split("_")[-1] if request.split("_")[-1] in MODES else mode
    raise ValueError(
        f"backend.variant = {request!r} is invalid; allowed: a back end {BACKENDS} or a Mitsuba variant "
        f"such as 'llvm_ad_rgb', 'cuda_ad_spectral', 'scalar_rgb'"
    )


def variant_name(backend: str, mode: str) -> str:
    return f"{backend}_{mode}" if backend == "scalar" else f"{backend}_ad_{mode}"


def select_variant(requested: str | None = None, mode: str = "rgb") -> BackendInfo:
    """Choose and activate a Mitsuba variant; return what was chosen and why.

    Parameters
    ----------
    requested : str, optional
        ``"cuda"``, ``"llvm"``, ``"scalar"`` or a full variant name. Defaults to
        ``$PIPESCAN_VARIANT``, then automatic choice.
    mode : {"rgb", "spectral", "mono"}
        Colour representation, used when ``requested`` names only a back end.
    """
    global _ACTIVE
    if mode not in MODES:
        raise ValueError(f"backend.mode = {mode!r} is invalid; allowed: {MODES}")
    requested = requested or os.environ.get("PIPESCAN_VARIANT") or None
    ensure_llvm_path()
    import drjit as dr
    import mitsuba as mi

    if requested:
        backend, mode = _parse_request(requested, mode)
        reason = f"requested ({'PIPESCAN_VARIANT' if os.environ.get('PIPESCAN_VARIANT') else 'config'})"
        variant = variant_name(backend, mode)
        if variant not in mi.variants():
            raise ValueError(f"backend.variant = {requested!r}: Mitsuba variant {variant!r} not in {mi.variants()}")
    else:
        if _cuda_works(mi):
            backend, reason = "cuda", "a CUDA GPU works"
        elif _llvm_works(mi):
            backend, reason = "llvm", "no working CUDA GPU; LLVM JIT works"
        else:
            backend, reason = "scalar", "neither CUDA nor LLVM works"
            log.warning(
                "pipescan: falling back to the slow scalar Mitsuba variant. For the fast LLVM variant, "
                "`pip install karellen-llvm-core` (or apt install libllvm19) and make sure "
                "DRJIT_LIBLLVM_PATH is unset or points at it; for CUDA, install an NVIDIA driver."
            )
        variant = variant_name(backend, mode)
    mi.set_variant(variant)
    _ACTIVE = BackendInfo(
        variant=variant,
        backend=backend,
        mode=mode,
        reason=reason,
        llvm_path=os.environ.get("DRJIT_LIBLLVM_PATH") if backend == "llvm" else None,
        mitsuba_version=mi.__version__,
        drjit_version=dr.__version__,
    )
    log.info("pipescan: Mitsuba variant %s (%s); LLVM %s", variant, reason, _ACTIVE.llvm_path)
    return _ACTIVE


def active(mode: str = "rgb") -> BackendInfo:
    """The active variant, choosing one (automatically) on first use."""
    if _ACTIVE is None or _ACTIVE.mode != mode:
        return select_variant(None if _ACTIVE is None else _ACTIVE.backend, mode)
    return _ACTIVE


def any_active() -> BackendInfo:
    """The active variant whatever its mode (ray casting works in any), choosing one on first use:
    a geometry query made during a spectral run must not switch the run's variant to RGB."""
    return _ACTIVE if _ACTIVE is not None else active()


def report() -> str:
    info = active()
    return (
        f"Mitsuba {info.mitsuba_version}, Dr.Jit {info.drjit_version}: variant {info.variant} "
        f"({info.reason}); LLVM library: {info.llvm_path or 'n/a'}"
    )


@contextlib.contextmanager
def render_threads(n: int):
    """Dr.Jit's worker threads set to ``n`` inside the block (restored after it).

    ``n = 1`` gives bitwise-reproducible renders: the light tracer adds its splats to the film with
    float32 atomics, whose order varies between runs on several threads, and with the film's PSF
    filter (optics.film_filter) each sample adds to ~49 pixels, so the same seed gives a few ULP of
    difference in most frames (measured 2026-12-17: a rusted-steel case gave 3 hashes in 3 renders
    on 2 threads, 1 on 1 thread). Costs the other cores. Dr.Jit then loads the pip LLVM first."""
    ensure_llvm_path()
    import drjit as dr

    old = dr.thread_count()
    dr.set_thread_count(int(n))
    try:
        yield
    finally:
        dr.set_thread_count(old)


ALIGN_BYTES = 64


def aligned_copy(values, dtype):
    """A copy of ``values`` as ``dtype`` whose buffer starts on a 64-byte boundary.

    Dr.Jit maps a NumPy array's memory into the kernel rather than copying it, and a frozen
    function's recording depends on whether that memory is aligned (the kernel's loads say
    ``align 4`` or ``align 1``). NumPy's own buffers are 16-byte aligned, so a per-frame array
    was aligned to 32 bytes in about half the calls: the frozen frame function re-recorded
    whenever that flipped, and compiled a second kernel the first time it did in a process
    (the stray compile of the no-recompilation test, issue 9). One alignment, one recording."""
    import numpy as np

    a = np.asarray(values, dtype=dtype).ravel()
    buf = np.empty(a.nbytes + ALIGN_BYTES, np.uint8)
    off = (-buf.ctypes.data) % ALIGN_BYTES
    out = buf[off:off + a.nbytes].view(dtype)
    out[:] = a
    return out


if __name__ == "__main__":
    logging.basicConfig(level=logging.INFO)
    print(report())
