"""Importing Mitsuba with the right LLVM and variant, once per process.

Dr.Jit's LLVM backend loads libLLVM at run time. Debian 12's LLVM 15 crashes Mitsuba's llvm
variants on this CPU, so DRJIT_LIBLLVM_PATH is pointed at LLVM 19 when it is installed and the
variable is not set already. The variant is `llvm_ad_rgb` (vectorized over all cores) when a
tiny kernel compiles and runs; otherwise `scalar_rgb`, the fallback that version(),
availability() and render.json report (the wavefront methods need a JIT variant and refuse).
"""

from __future__ import annotations

import functools
import glob
import os

PREFERRED = "llvm_ad_rgb"
FALLBACK = "scalar_rgb"
LLVM_CANDIDATES = (
    "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1",
    "/usr/lib/x86_64-linux-gnu/libLLVM-19.so",
    "/usr/lib/llvm-19/lib/libLLVM.so.1",
    "/usr/lib/llvm-19/lib/libLLVM-19.so",
)


def _point_at_llvm() -> None:
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return
    for path in LLVM_CANDIDATES + tuple(sorted(glob.glob("/usr/lib/x86_64-linux-gnu/libLLVM*19*"))):
        if os.path.exists(path):
            os.environ["DRJIT_LIBLLVM_PATH"] = path
            return


@functools.lru_cache(maxsize=1)
def load() -> tuple[object, object, str, str]:
    """(mitsuba module, drjit module, variant, why the preferred variant is not used or "")."""
    _point_at_llvm()
    import drjit as dr
    import mitsuba as mi

    why = ""
    if PREFERRED in mi.variants():
        try:
            mi.set_variant(PREFERRED)
            probe = dr.arange(mi.UInt32, 8) * mi.UInt32(3)
            dr.eval(probe)
            if int(probe.numpy()[7]) != 21:
                raise RuntimeError("probe kernel returned a wrong value")
            return mi, dr, PREFERRED, ""
        except Exception as e:  # noqa: BLE001 - the reason is reported
            why = f"{PREFERRED} unusable ({e}); "
    else:
        why = f"{PREFERRED} not compiled in this Mitsuba; "
    mi.set_variant(FALLBACK)
    return mi, dr, FALLBACK, why + f"fell back to {FALLBACK}"
