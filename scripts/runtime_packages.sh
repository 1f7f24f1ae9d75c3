#!/usr/bin/env bash
# The Debian packages a built checkout needs to run (not to build or test): the packages owning
# every shared library the native binaries and the .venv's extension modules link to, plus those
# loaded at run time by name (dlopen), which no link records. One name a line, on stdout; the
# Dockerfile's runtime stage installs them.
set -euo pipefail
cd "$(dirname "$0")/.."
DLOPENED=(
  python3 ca-certificates git   # the venv's interpreter; provenance's git revision
  mesa-vulkan-drivers           # lavapipe, the Vulkan backend's driver without a GPU
  libllvm19                     # Dr.Jit's LLVM back end (renderers/mitsuba/env.py)
  libegl1 libegl-mesa0          # pyvista's off-screen preview: EGL, and Mesa's software
  libgl1-mesa-dri               # OpenGL driver behind it (without it VTK crashes); the build
                                # stage has it only through chromium's dependencies
)
owner() {   # dpkg knows a library by the path it shipped (/lib or /usr/lib: usrmerge)
  dpkg -S "$1" 2>/dev/null || dpkg -S "$(readlink -f "$1")" 2>/dev/null || dpkg -S "/usr$1" 2>/dev/null || true
}
{
  printf '%s\n' "${DLOPENED[@]}"
  { find build -maxdepth 2 -type f -perm -u+x -name 'visreuse-*'; find .venv/lib -name '*.so*' -type f; } |
    xargs -r ldd 2>/dev/null | awk '/=> \// {print $3}' | grep -v "^$PWD/" | sort -u |
    while read -r lib; do owner "$lib"; done | cut -d: -f1 | tr ',' '\n' | awk '{print $1}'
} | sed 's/:.*//' | grep . | sort -u
