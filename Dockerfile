# Containerized evaluation: Debian 12 and the README's own set-up script (pinned Python
# packages from requirements.lock), `visreuse run` by default, results in a mounted volume.
#   docker build -t visreuse . && docker run -v "$PWD/results:/visreuse/results" visreuse
FROM debian:12
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends python3 python3-venv make git ca-certificates \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /visreuse
COPY . .
RUN bash scripts/setup.sh
VOLUME /visreuse/results
CMD [".venv/bin/visreuse", "run"]
