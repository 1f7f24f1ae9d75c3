#!/usr/bin/env bash
# Builds the project's image and runs in it what docs/container.md says a user runs there: a batch with
# results/ bind-mounted (owned by the invoking user) and a short test selection. `make container`
# and CI (.ci/run) call it.
#
# Engine: a real Docker engine where one answers (`docker info`); otherwise podman without any
# registry: Debian's debootstrap (minbase, bookworm) makes a root filesystem, `podman import`
# makes it the local image debian:12 (once; podman's storage caches it), `podman build
# --pull=never` builds on it. podman runs with runc (crun refuses hybrid cgroups) and lower
# ulimits. Behind a TLS-intercepting proxy the host's /etc/pip.conf and the CA bundle it names
# are mounted into the build (podman only: `docker build` has no volumes).
#
#   scripts/container_check.sh [SPEC.toml]      default: pipeline/batch/default_spec.toml (what `visreuse run` runs)
# Environment: VISREUSE_IMAGE (tag, default visreuse:check), CONTAINER_TESTS (pytest -k
# selection), CONTAINER_RESULTS (host folder for results, default build/container-results),
# DEBIAN_MIRROR (debootstrap's mirror).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
IMAGE=${VISREUSE_IMAGE:-visreuse:check}
SPEC=${1:-pipeline/batch/default_spec.toml}
RESULTS=${CONTAINER_RESULTS:-$ROOT/build/container-results}
# The image's own set-up (container, deploy units), the CLI, the scenes, one backend's contract and
# the scene preview (which needs the image's EGL).
TESTS=${CONTAINER_TESTS:-test_container or test_deploy or test_cli or test_scenes or test_embree_contract or scene_previews}
MIRROR=${DEBIAN_MIRROR:-http://deb.debian.org/debian}
log() { echo "container_check: $*" >&2; }
elapsed() { echo $(( $(date +%s) - $1 )); }
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi

apt_install() {   # only the missing ones: apt-get update is slow
  local missing=() p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  log "installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

base_image_podman() {   # debian:12 from Debian's own packages, made once
  if podman image exists debian:12; then return 0; fi
  local t0 rootfs
  t0=$(date +%s)
  rootfs=$(mktemp -d /tmp/visreuse-rootfs.XXXXXX)
  log "making debian:12 with debootstrap (minbase, bookworm) from $MIRROR"
  $SUDO debootstrap --variant=minbase bookworm "$rootfs" "$MIRROR" >/dev/null
  $SUDO tar -C "$rootfs" -c . | podman import - debian:12 >/dev/null
  $SUDO rm -rf "$rootfs"
  log "debian:12 made in $(elapsed "$t0") s"
}

# Registries down is not a failure of this project: without Debian's archive or PyPI the image
# cannot be built, so the check says so and stops (exit 0) unless CONTAINER_REQUIRED=1.
registries_reachable() {
  local pip=pip3
  [ -x .venv/bin/pip ] && pip=.venv/bin/pip
  timeout 60 apt-get -o Acquire::Retries=3 -qq update >/dev/null 2>&1 || return 1
  timeout 60 "$pip" index versions --retries 3 pip >/dev/null 2>&1 || return 1
}
if ! registries_reachable; then
  log "SKIPPED: Debian's archive or PyPI is unreachable from here, so the image cannot be built"
  [ "${CONTAINER_REQUIRED:-0}" = 1 ] && exit 1
  exit 0
fi

if command -v docker >/dev/null && docker info >/dev/null 2>&1; then
  ENGINE=(docker)
  BUILD_OPTS=()
  RUN_OPTS=()
else
  apt_install podman runc debootstrap uidmap
  ENGINE=(podman --runtime runc)
  ULIMITS=(--ulimit nofile=20000:20000 --ulimit nproc=32768:32768)
  BUILD_OPTS=(--pull=never "${ULIMITS[@]}")
  RUN_OPTS=("${ULIMITS[@]}")
  bundle=$(sed -n 's/^\s*cert\s*=\s*//p' /etc/pip.conf 2>/dev/null | head -1)
  if [ -n "$bundle" ] && [ -f "$bundle" ]; then
    # Mounted beside, not over, the image's own bundle: ca-certificates' set-up replaces that one.
    log "mounting the host's pip configuration and its CA bundle ($bundle) into the build"
    pipconf=$(mktemp -d /tmp/visreuse-pipconf.XXXXXX)
    trap 'rm -rf "$pipconf"' EXIT
    sed "s|^\(\s*cert\s*=\s*\).*|\1/etc/visreuse-build-ca.crt|" /etc/pip.conf > "$pipconf/pip.conf"
    BUILD_OPTS+=(-v "$pipconf/pip.conf:/etc/pip.conf:ro" -v "$bundle:/etc/visreuse-build-ca.crt:ro")
  fi
  base_image_podman
fi
[ "${1:-}" = "--base-only" ] && exit 0

t0=$(date +%s)
log "building $IMAGE with ${ENGINE[*]}"
nice "${ENGINE[@]}" build "${BUILD_OPTS[@]}" --target build -t "$IMAGE-build" .
nice "${ENGINE[@]}" build "${BUILD_OPTS[@]}" -t "$IMAGE" .
build_s=$(elapsed "$t0")
size=$("${ENGINE[@]}" image inspect --format '{{.Size}}' "$IMAGE")
log "built in $build_s s; runtime image $((size / 1000000)) MB"

# What docs/container.md says a user runs: the batch, results/ bind-mounted, as the invoking user (--user).
# Invoked as root, it runs as an unprivileged user instead: what --user must work for.
if [ "$(id -u)" -eq 0 ]; then RUN_AS=${CONTAINER_USER:-1000:1000}; else RUN_AS="$(id -u):$(id -g)"; fi
mkdir -p "$RESULTS"
[ "$(id -u)" -eq 0 ] && chown -R "$RUN_AS" "$RESULTS"
t0=$(date +%s)
"${ENGINE[@]}" run --rm "${RUN_OPTS[@]}" --user "$RUN_AS" \
  -v "$RESULTS:/visreuse/results" "$IMAGE" .venv/bin/visreuse run "$SPEC"
run_s=$(elapsed "$t0")
report=$(ls -d "$RESULTS"/reports/run-*/index.html 2>/dev/null | sort -V | tail -1)
[ -n "$report" ] || { log "no report under $RESULTS/reports after the run"; exit 1; }
not_mine=$(find "$RESULTS" ! -user "${RUN_AS%%:*}" | head -3)
[ -z "$not_mine" ] || { log "results not owned by uid ${RUN_AS%%:*}: $not_mine"; exit 1; }
# The runtime image's own OpenGL (EGL + Mesa): the preview is the one part that needs it.
if grep -q "pyvista rendering failed" "$report"; then
  log "the scene preview failed in the runtime image: $(grep -o 'pyvista rendering failed[^<]*' "$report" | head -1)"
  exit 1
fi
log "batch ($SPEC) in $run_s s: $report"

# A short test selection in the build stage's image (the runtime image has no pytest).
t0=$(date +%s)
"${ENGINE[@]}" run --rm "${RUN_OPTS[@]}" "$IMAGE-build" .venv/bin/python -m pytest -q -x -k "$TESTS"
log "tests ($TESTS) in $(elapsed "$t0") s"
log "ok: build ${build_s} s, batch ${run_s} s, image $((size / 1000000)) MB"
