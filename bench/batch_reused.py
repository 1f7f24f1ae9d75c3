"""A finished batch run again with every job reused: what `visreuse run` does on it (verification,
scoring, stage two, manifest) without the report, its phase lines printed as the run prints them.

    cp -a /tmp/base /tmp/copy && cp /tmp/base/store.sqlite /tmp/copy-store.sqlite
    PYTHONPATH=$PWD .venv/bin/python bench/batch_reused.py /tmp/copy /tmp/copy-store.sqlite [SPEC]

Run it with a fresh copy of the finished batch's store each time (each run adds a run to it)."""

from __future__ import annotations

import sys

from pipeline.batch import spec as spec_mod
from pipeline.batch.phases import lines
from pipeline.batch.run import run_batch


def main(out: str, store: str, spec_path: str | None = None) -> None:
    summary = run_batch(spec_mod.load(spec_path), store, out, progress=False)
    print(f"run {summary.run_id}: {summary.counts}")
    for line in lines(summary.phases):
        print(line)


if __name__ == "__main__":
    main(*sys.argv[1:])
