#!/usr/bin/env bash
# The one set-up of visreuse on a fresh Debian 12 machine (root): apt packages, the .venv,
# the native builds. `make run`, `make test` and the Dockerfile all call this script, so the
# set-up is written once. Idempotent: each step is skipped when its inputs did not change.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libembree-dev libtbb-dev libopenexr-dev nlohmann-json3-dev
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools glslc
  libllvm19 chromium python3-venv
)
stamp() { echo "$ROOT/build/.stamp-$1"; }
mkdir -p build

# 1. apt: only when a package is missing (dpkg-query is fast, apt-get update is not).
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing apt packages: ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# 2. Python venv from the lock file; reinstalled only when the lock or pyproject changes.
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
want=$(cat requirements.lock pyproject.toml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$(stamp venv)" 2>/dev/null)" != "$want" ]; then
  echo "setup: installing Python packages"
  .venv/bin/pip install -q --upgrade pip
  .venv/bin/pip install -q -r requirements.lock
  .venv/bin/pip install -q --no-deps -e .
  echo "$want" > "$(stamp venv)"
fi

# 3. Native backends (CMake knows what changed).
for backend in embree vulkan; do
  if [ -f "renderers/$backend/CMakeLists.txt" ]; then
    cmake -S "renderers/$backend" -B "build/$backend" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
    cmake --build "build/$backend" --parallel "$(nproc)"
  fi
done
echo "setup: ready"
