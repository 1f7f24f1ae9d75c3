"""What every section reads: the run's rows from the store and where to write files."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from core.params import parse_sets
from pipeline.store import Store

DEFAULT_PARAMS = json.dumps(parse_sets({}), sort_keys=True)


@dataclass
class ReportContext:
    store: Store
    run_id: int
    out: Path
    run: dict = field(default_factory=dict)
    jobs: pd.DataFrame = None
    wide: pd.DataFrame = None  # one row per job, whole-job metrics as columns (+ job columns)
    scenes: pd.DataFrame = None

    @classmethod
    def open(cls, store: Store, run_id: int, out: Path) -> ReportContext:
        ctx = cls(store, run_id, out)
        ctx.run = store.run(run_id)
        ctx.jobs = store.jobs(run_id)
        wide = store.metrics_wide(run_id)
        jobs = ctx.jobs.rename(columns={"key": "job_key"})
        ctx.wide = (
            jobs.merge(
                wide.drop(columns=[c for c in ("scene", "backend", "method", "params", "seed") if c in wide]),
                on="job_key",
                how="left",
            )
            if not wide.empty
            else jobs
        )
        ctx.scenes = store.scenes(run_id)
        for sub in ("images", "plots"):
            (out / sub).mkdir(parents=True, exist_ok=True)
        return ctx

    def path(self, sub: str, name: str) -> tuple[Path, str]:
        """(file to write, its URL relative to index.html)."""
        return self.out / sub / name, f"{sub}/{name}"

    def scene_names(self) -> list[str]:
        names = list(self.scenes.name) if not self.scenes.empty else []
        return names + sorted(set(self.jobs.scene) - set(names))

    def column(self, name: str) -> pd.Series:
        return (
            self.wide[name] if name in self.wide else pd.Series([float("nan")] * len(self.wide), index=self.wide.index)
        )
