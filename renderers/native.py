"""A backend that is a native binary reading the interchange (Embree, Vulkan): the shared
Python side of running it, so each such plugin only says where its binary is."""
from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from pipeline import interchange
from pipeline.provenance import ROOT, git_revision
from pipeline.usd_loader import load_scene

from .base import Job, Renderer, RenderError, RenderResult
from .params import METHODS


class NativeBinaryRenderer(Renderer):
    binary_name: str = ""          # e.g. "visreuse-embree", built under build/<name>/
    build_folder: str = ""
    env_override: str = ""         # an environment variable that may point at the binary
    supports_raw_ray_baseline = True   # render(raw_ray_baseline=True): --raw-ray-baseline
    methods = METHODS

    def built_binary(self) -> Path:
        """Where the set-up builds it."""
        return ROOT / "build" / self.build_folder / self.binary_name

    def binary(self) -> Path:
        """The binary a render runs: the environment override, else the built one."""
        if self.env_override and os.environ.get(self.env_override):
            return Path(os.environ[self.env_override])
        return self.built_binary()

    @functools.lru_cache(maxsize=8)  # noqa: B019 (renderers are the registry's process-wide instances)
    def _probe(self) -> tuple[str, str]:
        exe = self.binary()
        if not exe.exists():
            return "", f"binary {exe} is missing (run `make setup` to build it)"
        try:
            p = subprocess.run([str(exe), "--version"], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError) as e:
            return "", f"binary {exe} does not run: {e}"
        if p.returncode != 0:
            return "", f"binary {exe} --version failed: {(p.stderr or p.stdout).strip()}"
        return p.stdout.strip(), ""

    def version(self) -> str:
        return self._probe()[0] or "unavailable"

    def availability(self) -> tuple[bool, str]:
        v, why = self._probe()
        return (bool(v), why)

    def extra_arguments(self, job: Job) -> list[str]:
        return []

    def render(self, job: Job, raw_ray_baseline: bool = False) -> RenderResult:
        """raw_ray_baseline: also time a bare loop over the same shadow rays (benchmarks)."""
        params = self.checked_params(job)
        out = Path(job.out)
        out.mkdir(parents=True, exist_ok=True)
        scene = load_scene(job.scene, resolution=job.resolution)
        workdir = Path(tempfile.mkdtemp(prefix="visreuse-scene-"))
        try:
            header = interchange.write(scene, workdir)
            cmd = [str(self.binary()), "--scene", str(workdir), "--method", job.method, "--out", str(out),
                   "--spp", str(job.spp), "--seed", str(job.seed)]
            if job.frames is not None:
                cmd += ["--frames", str(job.frames)]
            for key, value in params.items():
                cmd += ["--set", f"{key}={value}"]
            cmd += self.extra_arguments(job)
            if raw_ray_baseline:
                cmd.append("--raw-ray-baseline")
            # OpenMP threads that spin while waiting steal the core the batch's own Python needs
            # and inflate small frames' times ~5x on 2 cores (measured); sleep instead.
            env = {**os.environ, "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "passive")}
            p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        finally:
            shutil.rmtree(workdir, ignore_errors=True)
        if p.returncode != 0:
            msg = (p.stderr or p.stdout).strip() or f"exit code {p.returncode}"
            raise RenderError(f"{self.name} {job.method} on {job.scene}: {msg}")
        record_path = out / "render.json"
        record = json.loads(record_path.read_text())
        record.update(params=params, job=job.to_json(), scene=str(job.scene), git_revision=git_revision(),
                      scene_hash=header["scene_hash"], approximations=scene.approximations)
        record_path.write_text(json.dumps(record, indent=1))
        return RenderResult(out, [out / f for f in record["frame_files"]], record)
