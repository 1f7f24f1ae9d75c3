#!/usr/bin/env bash
# The [denoise] stage's time on a batch (bench/README.md "Denoised frames"): bench/denoise_spec.toml
# rendered once, then run again on the same results folder (every job reused), alternately with
# the stage and every frame denoised afresh (the denoised/ folder removed first), with the stage
# and the denoised frames reused, and without the stage; REPEATS rounds. Prints each run's wall
# time (the whole `visreuse run`, report included) and its batch phases (the manifest's).
#   bench/denoise_ab.sh [OUT] [REPEATS]      (PYTHON: the interpreter, default .venv/bin/python)
set -euo pipefail
OUT=${1:-/tmp/denoise_ab}
REPEATS=${2:-2}
PY=${PYTHON:-.venv/bin/python}
mkdir -p "$OUT"
sed 's/^enabled = true/enabled = false/' bench/denoise_spec.toml > "$OUT/off.toml"
run() {  # label spec
  local t0 t1
  t0=$(date +%s.%N)
  "$PY" -m pipeline.cli run "$2" --store "$OUT/s.sqlite" --out "$OUT" --no-progress --json > "$OUT/last.json"
  t1=$(date +%s.%N)
  "$PY" - "$1" "$t0" "$t1" "$OUT/last.json" <<'PY'
import json, os, sys
label, t0, t1, path = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
s = json.load(open(path))
phases = json.load(open(s["manifest"]))["phases"]
print(f"{label:16s} wall {float(t1) - float(t0):6.1f} s  score {phases.get('score', 0):6.1f} s  "
      f"batch {phases.get('total', 0):6.1f} s  load {os.getloadavg()[0]:.1f}  {s['counts']}")
PY
}
run "first (renders)" bench/denoise_spec.toml
for i in $(seq "$REPEATS"); do
  rm -rf "$OUT/denoised"
  run "denoise, fresh" bench/denoise_spec.toml
  run "denoise, reused" bench/denoise_spec.toml
  run "no denoise" "$OUT/off.toml"
done
