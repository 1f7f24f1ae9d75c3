#!/usr/bin/env bash
# The one set-up of visreuse on a fresh Debian 12 machine (root): apt packages, the .venv,
# the native builds. `make run`, `make test` and the Dockerfile all call this script, so the
# set-up is written once. Idempotent: each step is skipped when its inputs did not change.
#   scripts/setup.sh               everything
#   scripts/setup.sh --deps-only   apt packages, the .venv's locked packages and the ray-query
#                                  lavapipe: what needs only requirements.lock, pyproject.toml and
#                                  this script (the Dockerfile's cached dependency layer)
set -euo pipefail
DEPS_ONLY=0
case "${1:-}" in
  --deps-only) DEPS_ONLY=1 ;;
  "") ;;
  *) echo "setup: unknown argument '$1' (usage: scripts/setup.sh [--deps-only])" >&2; exit 2 ;;
esac
cd "$(dirname "$0")/.."
ROOT=$PWD
APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libembree-dev libtbb-dev libopenexr-dev nlohmann-json3-dev
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers glslang-tools glslc
  libllvm19 chromium python3-venv
  libegl1 libegl-mesa0   # pyvista's off-screen preview renders through EGL (dlopen'd, so no wheel pulls it)
  systemd podman runc     # the deploy/ units run the image with podman (runc: hybrid cgroups);
                         # the tests check them with systemd-analyze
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
  .venv/bin/pip install -q -r requirements.lock   # the lock has hashes: pip checks every one
  .venv/bin/pip check
  echo "$want" > "$(stamp venv)"
fi
# The project itself (editable), once per pyproject and checkout path.
want=$(cat pyproject.toml <(echo "$ROOT") | sha256sum | cut -d' ' -f1)
if [ "$DEPS_ONLY" = 0 ] && [ "$(cat "$(stamp editable)" 2>/dev/null)" != "$want" ]; then
  .venv/bin/pip install -q --no-deps -e .
  echo "$want" > "$(stamp editable)"
fi

# 3. Native backends, one CMake project (renderers/CMakeLists.txt; CMake knows what changed):
#    the binaries land in build/embree and build/vulkan.
if [ "$DEPS_ONLY" = 0 ]; then
  cmake -S renderers -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build build --parallel "$(nproc)"
fi
# 4. A second lavapipe with VK_KHR_ray_query, for the Vulkan backend's ray-query traversal:
#    Debian 12's Mesa 22.3 lacks the extension, bookworm-backports' Mesa 25.0 has it. Its ICD is
#    unpacked under build/ (not installed: the system's driver stays the default) and used by
#    pointing VK_ICD_FILENAMES at build/lavapipe-ray-query/lvp_icd.json (tests do; see
#    renderers/vulkan/README.md). The version is pinned; backports keeps only its newest, so
#    when the pin is gone the newest is taken and named.
MESA_RQ_VERSION=25.0.7-2~bpo12+1
RQ=build/lavapipe-ray-query
if [ "$(cat "$(stamp lavapipe-rq)" 2>/dev/null)" != "$MESA_RQ_VERSION" ]; then
  echo "setup: fetching Mesa $MESA_RQ_VERSION (lavapipe with ray query) from bookworm-backports"
  rm -rf "$RQ" && mkdir -p "$RQ/lists/partial" "$RQ/cache/archives/partial" "$RQ/deb"
  printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
    > "$RQ/backports.sources"
  APT_RQ=(-o Dir::Etc::SourceList="$ROOT/$RQ/backports.sources" -o Dir::Etc::SourceParts=/dev/null
          -o Dir::State::Lists="$ROOT/$RQ/lists" -o Dir::Cache="$ROOT/$RQ/cache" -o Debug::NoLocking=1)
  apt-get "${APT_RQ[@]}" update -qq
  (cd "$RQ/deb" && { apt-get "${APT_RQ[@]}" download "mesa-vulkan-drivers=$MESA_RQ_VERSION" 2>/dev/null ||
     { echo "setup: mesa-vulkan-drivers $MESA_RQ_VERSION is gone from backports; taking the newest"; \
       apt-get "${APT_RQ[@]}" download mesa-vulkan-drivers/bookworm-backports; }; })
  dpkg-deb -x "$RQ"/deb/mesa-vulkan-drivers_*.deb "$RQ/root"
  "$PY" - "$ROOT/$RQ" <<'PYEOF'
import json, pathlib, sys
rq = pathlib.Path(sys.argv[1])
icd = json.loads((rq / "root/usr/share/vulkan/icd.d/lvp_icd.json").read_text())
icd["ICD"]["library_path"] = str(rq / "root/usr/lib/x86_64-linux-gnu/libvulkan_lvp.so")
(rq / "lvp_icd.json").write_text(json.dumps(icd, indent=1))
PYEOF
  rm -rf "$RQ/lists" "$RQ/cache" "$RQ/deb"
  echo "$MESA_RQ_VERSION" > "$(stamp lavapipe-rq)"
fi
echo "setup: ready"
