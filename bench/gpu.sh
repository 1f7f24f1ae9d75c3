#!/usr/bin/env bash
# The Vulkan backend's GPU benchmark: builds, renders the shadow-noise scene (petit_coin) at
# 1920x1080 for each method on the first GPU device (or VISREUSE_VULKAN_DEVICE=INDEX|NAME), with
# each traversal the device offers (bvh-compute always, ray-query where VK_KHR_ray_query is), and
# prints per-pass GPU milliseconds (timestamp queries), the mean over the frames after warm-up,
# and the frame's shadow rays traced bare (--raw-ray-baseline) with total/raw.
# For a GPU machine with the project's set-up (a workstation); a lent machine without it takes
# bench/gpu_bundle.sh's bundle instead. The runs and the table: bench/gpu_run.sh, gpu_summary.py.
# Usage: bench/gpu.sh [FRAMES] [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES=${1:-8}
RES=${BENCH_RES:-1920x1080}   # smaller for a smoke test on lavapipe, e.g. BENCH_RES=128x72
OUT=${2:-build/bench-gpu}
PY=${PYTHON:-.venv/bin/python}
cmake -S renderers/vulkan -B build/vulkan -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/vulkan --parallel "$(nproc)"
BIN=build/vulkan/visreuse-vulkan
"$PY" - "$OUT/scene" "$RES" <<'PYEOF'
import sys
from core import interchange
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene
w, h = map(int, sys.argv[2].split("x"))
interchange.write(load_scene(resolve("petit_coin"), resolution=(w, h)), sys.argv[1])
PYEOF
exec bench/gpu_run.sh "$BIN" "$OUT/scene" "$OUT" "$FRAMES"
