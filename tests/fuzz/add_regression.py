"""Write the hand-minimised inputs of bugs the fuzzer found into tests/fuzz/crashes/ (each one
a fuzzer input: 4-byte header length, scene.json, scene.bin)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from make_corpus import pack  # noqa: E402

from core import interchange  # noqa: E402
from pipeline.scenes_index import resolve  # noqa: E402
from pipeline.usd.loader import load_scene  # noqa: E402


def main() -> None:
    header, blob = interchange.scene_to_header(load_scene(resolve("cornell"), resolution=(8, 6)))
    out = Path(__file__).with_name("crashes")
    out.mkdir(exist_ok=True)
    # nlohmann's get<int>() of a float far outside int's range: undefined behaviour (UBSan).
    (out / "ub-frames-7.7e60.bin").write_bytes(pack({**header, "frames": 7.77778e60}, blob))
    (out / "ub-count-float.bin").write_bytes(pack({**header, "emitters": {**header["emitters"], "count": 1e300}}, blob))
    # A shape whose element count overflows size_t when multiplied out.
    buffers = dict(header["buffers"])
    buffers["emitters"] = {**buffers["emitters"], "shape": [4294967296, 4294967296, 20]}
    (out / "overflow-shape.bin").write_bytes(pack({**header, "buffers": buffers}, blob))


if __name__ == "__main__":
    main()
