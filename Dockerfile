# Containerized evaluation: Debian 12 and the README's own set-up script (pinned, hash-checked
# Python packages from requirements.lock), `visreuse run` by default, results in a mounted volume.
#   docker build -t visreuse . && docker run --user "$(id -u):$(id -g)" -v "$PWD/results:/visreuse/results" visreuse
# Two stages: `build` is the whole set-up (compilers, test packages: `--target build` gives the
# image the tests run in); the final stage is debian:12 with only what running needs.
# scripts/container_check.sh builds both and runs them (with podman where no Docker engine runs).
FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends python3 python3-venv make git ca-certificates \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /visreuse
# Dependencies first: a source edit does not re-run apt or pip.
COPY requirements.lock pyproject.toml ./
COPY scripts/setup.sh scripts/
RUN bash scripts/setup.sh --deps-only && rm -rf /var/lib/apt/lists/* /root/.cache
COPY . .
RUN bash scripts/setup.sh && bash scripts/runtime_packages.sh > build/runtime-packages.txt

# What the runtime keeps of the build: no test packages, no object files, no test-only lavapipe.
FROM build AS pruned
RUN .venv/bin/pip uninstall -q -y pytest hypothesis iniconfig pluggy && .venv/bin/pip check \
    && rm -rf build/*/CMakeFiles build/lavapipe-ray-query tests \
    && find . -name __pycache__ -prune -exec rm -rf {} +

FROM debian:12
ENV DEBIAN_FRONTEND=noninteractive
# Any --user can run it: caches (Dr.Jit kernels, matplotlib) go to a writable HOME. Mesa's
# shader cache ignores HOME: without XDG_CACHE_HOME a uid with no passwd entry gets no cache,
# and lavapipe compiled every shader again in every Vulkan process (the default batch ran ~6x
# slower in the container than on the host; 4-5 s of compile a process).
ENV HOME=/tmp XDG_CACHE_HOME=/tmp/.cache
COPY --from=build /visreuse/build/runtime-packages.txt /tmp/runtime-packages.txt
RUN apt-get update -qq && xargs -a /tmp/runtime-packages.txt apt-get install -y -qq --no-install-recommends \
    && rm -rf /var/lib/apt/lists/* /tmp/runtime-packages.txt
COPY --from=pruned /visreuse /visreuse
WORKDIR /visreuse
# results/ writable by any --user (an unmounted volume starts as this folder); git may read a
# checkout another user owns, for provenance's revision.
RUN mkdir -p results && chmod 1777 results && printf '[safe]\n\tdirectory = /visreuse\n' >> /etc/gitconfig
VOLUME /visreuse/results
CMD [".venv/bin/visreuse", "run"]
