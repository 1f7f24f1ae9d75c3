"""The Embree initial pass's sphere-sample sincos lanes (renderers/embree/src/sphere_sincos.cpp)
against EmitterSet::pointOn, the scalar libm path every other pass evaluates a light sample with:
bit for bit on all 2^24 angles 2 pi v a sample can have (v = k / 2^24). On a CPU with AVX2 and FMA
the lanes must be the ones running (glibc's __sincosf_fma reproduced); if this glibc computes
sincosf another way, the start-up check falls back to libm and this test says so."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from render_helpers import embree


def cpu_has_avx2_and_fma() -> bool:
    cpuinfo = Path("/proc/cpuinfo")
    if not cpuinfo.exists():
        return False
    flags = next(
        (line.split(":", 1)[1].split() for line in cpuinfo.read_text().splitlines() if line.startswith("flags")), []
    )
    return "avx2" in flags and "fma" in flags


def test_sphere_sincos_lanes_equal_point_on_for_every_angle():
    exe = embree().binary().with_name("visreuse-embree-lane-check")
    result = json.loads(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
    assert result["values"] == 1 << 24
    assert result["differ"] == 0, f"{result['differ']} angles differ from pointOn ({result['kernel']})"
    if cpu_has_avx2_and_fma():
        assert result["kernel"] == "fma-lanes", "the lanes no longer match this glibc's sincosf: libm runs instead"
