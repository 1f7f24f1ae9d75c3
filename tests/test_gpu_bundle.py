"""The prepared GPU benchmark (bench/gpu_bundle.sh -> run.sh on a lent machine) works end to end
before any GPU is lent: bundled here, run on the ray-query lavapipe with only the bundle's own
libraries, it returns one records file with every method under both traversals and a table.
Never its timings: this checks the script a device session will spend its minutes on."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

from render_helpers import require

from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD

ROOT = Path(__file__).resolve().parent.parent


def test_bundle_runs_every_method_under_both_traversals(tmp_path):
    require("vulkan")
    bundle = tmp_path / "bundle"
    subprocess.run(
        ["bash", str(ROOT / "bench/gpu_bundle.sh"), "32x18", str(bundle)], check=True, cwd=ROOT, capture_output=True
    )
    libs = {p.name for p in (bundle / "lib").iterdir()}
    assert "libvulkan.so.1" in libs and any(n.startswith("libOpenEXR") for n in libs)
    assert not any(n.startswith(("libc.so", "libstdc++")) for n in libs)  # the device's own are newer
    out = tmp_path / "out"
    env = {
        k: v for k, v in os.environ.items() if k not in ("VK_DRIVER_FILES", "VK_ADD_DRIVER_FILES", "LD_LIBRARY_PATH")
    }
    env["VK_ICD_FILENAMES"] = str(RAY_QUERY_LAVAPIPE_ICD)
    p = subprocess.run([str(bundle / "run.sh"), str(out), "3"], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    records = json.loads((out / "renders.json").read_text())
    got = {(r["traversal"], r["method"]) for r in records}
    methods = {
        "restir",
        "bitterli2020",
        "wyman2021",
        "tokuyoshi2024",
        "tokuyoshi2024+bitterli2020",
        "tokuyoshi2024-rgb",
        "reference",
    }
    assert got == {(t, m) for t in ("bvh-compute", "ray-query") for m in methods}
    assert all("raw_ray_ms" in t for r in records for t in r["timings"])
    summary = (out / "summary.md").read_text()
    assert summary.count("| ray-query |") == 7 and "total / raw" in summary
    assert sorted(q.name for q in out.iterdir()) == ["devices.txt", "ray_query.txt", "renders.json", "summary.md"]
