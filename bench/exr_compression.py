"""Benchmark (not a test): what each lossless OpenEXR compression costs on the frames the native
binaries write. Reads the given EXRs (a render's frames), writes each again with every
compression through OpenImageIO (the same OpenEXR library the binaries link), and reports the
median write and read time over repeats (one thread, as the binaries write), the file size, and whether the pixels read back
identical (all float channels).

    .venv/bin/python bench/exr_compression.py FRAME.exr [FRAME.exr ...] [--repeats 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

COMPRESSIONS = ("zip", "zip:1", "zips", "piz", "rle", "none")


def read_all(path: str) -> tuple[oiio.ImageSpec, np.ndarray]:
    inp = oiio.ImageInput.open(path)
    if inp is None:
        raise SystemExit(f"{path}: cannot open ({oiio.geterror()})")
    spec = inp.spec()
    pixels = inp.read_image(0, 0, 0, spec.nchannels, oiio.FLOAT)
    inp.close()
    return spec, np.asarray(pixels, dtype=np.float32)


def write(path: str, spec: oiio.ImageSpec, pixels: np.ndarray, compression: str) -> None:
    out_spec = oiio.ImageSpec(spec)
    out_spec.attribute("compression", compression)
    out = oiio.ImageOutput.create(path)
    if out is None or not out.open(path, out_spec):
        raise SystemExit(f"{path}: cannot write ({oiio.geterror()})")
    out.write_image(pixels)
    out.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("frames", nargs="+")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    # One thread, as the binaries write (OpenEXR's global thread count 0: in the caller's thread).
    oiio.attribute("threads", 1)
    oiio.attribute("exr_threads", 1)
    print("| frame | compression | write ms | read ms | MB | pixels identical |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for frame in args.frames:
            spec, pixels = read_all(frame)
            times: dict[str, tuple[list[float], list[float]]] = {c: ([], []) for c in COMPRESSIONS}
            same: dict[str, bool] = {}
            for _ in range(args.repeats):  # interleaved: every compression once per repeat
                for c in COMPRESSIONS:
                    path = str(Path(tmp) / f"{c.replace(':', '-')}.exr")
                    start = time.perf_counter()
                    write(path, spec, pixels, c)
                    times[c][0].append((time.perf_counter() - start) * 1e3)
                    start = time.perf_counter()
                    _, back = read_all(path)
                    times[c][1].append((time.perf_counter() - start) * 1e3)
                    same[c] = same.get(c, True) and np.array_equal(back, pixels)
            for c in COMPRESSIONS:
                size = (Path(tmp) / f"{c.replace(':', '-')}.exr").stat().st_size / 1e6
                w, r = statistics.median(times[c][0]), statistics.median(times[c][1])
                print(
                    f"| {Path(frame).name} {spec.width}x{spec.height} | {c} | {w:.1f} | {r:.1f} | {size:.2f} | {same[c]} |"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
