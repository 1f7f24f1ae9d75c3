#!/usr/bin/env bash
# The Vulkan GPU benchmark's device-side half: renders SCENE_DIR (an interchange folder) with
# every method, with each traversal the device offers (bvh-compute always, ray-query where
# VK_KHR_ray_query is), --raw-ray-baseline, and writes OUT/renders.json (every render.json,
# one list: the lent machine returns at most 8 files) and OUT/summary.md (bench/gpu_summary.py).
# Needs only the binary, its libraries and python3's standard library.
#   bench/gpu_run.sh BIN SCENE_DIR OUT [FRAMES] [SUMMARY_PY]
set -uo pipefail
BIN=$1 SCENE=$2 OUT=$3 FRAMES=${4:-8}
SUMMARY=${5:-$(dirname "$0")/gpu_summary.py}
DEVICE=${VISREUSE_VULKAN_DEVICE:-}
mkdir -p "$OUT/renders"
"$BIN" --list-devices | tee "$OUT/devices.txt"
TRAVERSALS=(bvh-compute)
if "$BIN" --selected --traversal ray-query ${DEVICE:+--device "$DEVICE"} >/dev/null 2>"$OUT/ray_query.txt"; then
  TRAVERSALS+=(ray-query)
else
  echo "ray-query: $(cat "$OUT/ray_query.txt")"
fi
failed=0
for traversal in "${TRAVERSALS[@]}"; do
  for method in restir bitterli2020 wyman2021 tokuyoshi2024 tokuyoshi2024+bitterli2020 tokuyoshi2024-rgb reference; do
    frames=$FRAMES; extra=()
    if [ "$method" = reference ]; then frames=3; extra=(--spp 64); fi
    dir="$OUT/renders/$traversal-$method"
    if ! "$BIN" --scene "$SCENE" --method "$method" --out "$dir" --frames "$frames" --seed 1 --traversal "$traversal" \
         --raw-ray-baseline ${DEVICE:+--device "$DEVICE"} "${extra[@]}" >"$dir.log" 2>&1; then
      echo "FAILED: $traversal $method: $(tail -3 "$dir.log")"; failed=1
    fi
    rm -f "$dir"/*.exr   # the images stay behind: only the records travel back
  done
done
python3 - "$OUT" <<'PYEOF'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
records = [json.loads(p.read_text()) for p in sorted(out.glob("renders/*/render.json"))]
(out / "renders.json").write_text(json.dumps(records))
PYEOF
python3 "$SUMMARY" "$OUT/renders.json" | tee "$OUT/summary.md"
rm -rf "$OUT/renders"
exit $failed
