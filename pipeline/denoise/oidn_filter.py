"""Intel Open Image Denoise through PyPI's `oidn` (OIDN 1.4.3 and its TBB, bundled, behind a
minimal ctypes binding: the extra `visreuse[denoise]`). The binding lacks oidnSetFilter1b, so the
filter's `hdr` and `cleanAux` flags are set through the bundled library's own symbol.

One device for the process; a committed RT filter kept per (width, height, guides) and run under
a lock (a device runs one filter at a time anyway, on all its threads)."""

from __future__ import annotations

import ctypes
import threading

import numpy as np

from core.extras import missing


class DenoiserUnavailable(RuntimeError):
    pass


class DenoiserError(RuntimeError):
    pass


_STATE: dict = {}
_LOCK = threading.Lock()  # one filter at a time
_INIT = threading.Lock()  # one device: the scoring threads' first calls race for it


def available() -> tuple[bool, str]:
    why = missing("oidn")
    return (why is None, why or "")


def _binding():
    """The oidn module and the bundled library's ctypes handle (oidn's own, loaded at import)."""
    why = missing("oidn")
    if why is not None:
        raise DenoiserUnavailable(why)
    import oidn

    lib = getattr(oidn, "__lib_oidn")  # module level: the name is not mangled
    set1b = lib.oidnSetFilter1b
    set1b.argtypes, set1b.restype = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_bool], None
    error = lib.oidnGetDeviceError
    error.argtypes, error.restype = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_char_p)], ctypes.c_int
    return oidn, set1b, error


def version() -> str:
    """What the cache key and the store say denoised a frame."""
    oidn, _, _ = _state()["binding"]
    return f"OIDN {oidn.oidn_version} (oidn {oidn.oidn_py_version}) RT hdr"


def _state() -> dict:
    with _INIT:
        if not _STATE:
            binding = _binding()
            oidn = binding[0]
            device = oidn.NewDevice(oidn.DEVICE_TYPE_CPU)
            oidn.CommitDevice(device)
            _STATE.update(binding=binding, device=device, filters={})
            _check()
    return _STATE


def _check() -> None:
    _, _, error = _STATE["binding"]
    message = ctypes.c_char_p()
    code = error(_STATE["device"], ctypes.byref(message))
    if code != 0:
        raise DenoiserError(f"OIDN error {code}: {(message.value or b'').decode(errors='replace')}")


def _image(a: np.ndarray, name: str, shape: tuple[int, int]) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float32)  # the binding shares the buffer: keep it alive here
    if a.shape != (*shape, 3):
        raise DenoiserError(f"{name}: expected an (H, W, 3) image of {shape[1]}x{shape[0]}, got {a.shape}")
    if not np.isfinite(a).all():
        raise DenoiserError(f"{name}: has non-finite values")
    return a


def denoise(color: np.ndarray, albedo: np.ndarray | None = None, normal: np.ndarray | None = None) -> np.ndarray:
    """The HDR colour (H, W, 3, linear) denoised, guided by albedo ([0, 1]) and normal where both
    are given: noise-free guides (the primary hit through the pixel centre), so `cleanAux`."""
    shape = color.shape[:2]
    inputs = {"color": _image(color, "color", shape)}
    if (albedo is None) != (normal is None):
        raise DenoiserError("albedo and normal go together (OIDN takes a normal only beside an albedo)")
    if albedo is not None and normal is not None:
        inputs["albedo"] = np.clip(_image(albedo, "albedo", shape), 0.0, 1.0)
        inputs["normal"] = _image(normal, "normal", shape)
    output = np.zeros_like(inputs["color"])
    with _LOCK:
        st = _state()
        oidn, set1b, _ = st["binding"]
        key = (shape, len(inputs))
        f = st["filters"].get(key)
        if f is None:
            f = st["filters"][key] = oidn.NewFilter(st["device"], "RT")
        h, w = shape
        for name, a in inputs.items():
            oidn.SetSharedFilterImage(f, name, a, oidn.FORMAT_FLOAT3, w, h)
        oidn.SetSharedFilterImage(f, "output", output, oidn.FORMAT_FLOAT3, w, h)
        set1b(f, b"hdr", True)
        set1b(f, b"cleanAux", len(inputs) == 3)
        oidn.CommitFilter(f)
        oidn.ExecuteFilter(f)
        _check()
    return output
