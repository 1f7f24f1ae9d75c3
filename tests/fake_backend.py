"""A tiny in-Python backend for batch tests: writes the render-output contract
(docs/interchange.md) with synthetic images, no USD, no native code. Reference = a smooth
image with a moving dark band; a method = the reference * (1 + noise) * a per-method gain."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from pipeline.batch.scenes import SceneInfo
from pipeline.metrics.images import write_exr
from renderers.base import Job, RenderError, Renderer, RenderResult

GAIN = {"bitterli2020": 0.85}


def scene_image(w, h, frame):
    x = np.linspace(0.2, 1.0, w)[None, :, None] * np.ones((h, 1, 1))
    img = x * np.array([0.9, 0.7, 0.5])
    band = 2 * frame % max(w - 4, 1)
    img[:, band:band + 4] *= 0.05
    return img.astype(np.float32)


class FakeRenderer(Renderer):
    name = "fake"
    methods = ("restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "reference")
    features = frozenset({"rect", "sphere", "animation"})

    def __init__(self, fail=(), sleep=0.0, crash=()):
        self.fail, self.sleep, self.crash = tuple(fail), sleep, tuple(crash)

    def version(self):
        return "fake-1"

    def availability(self):
        return True, ""

    def render(self, job: Job) -> RenderResult:
        if job.method in self.fail:
            raise RenderError(f"{job.method}: simulated failure")
        if job.method in self.crash:
            import os
            os._exit(3)      # a segfaulting backend, as the pool sees it
        out = Path(job.out)
        out.mkdir(parents=True, exist_ok=True)
        w, h = job.resolution
        rng = np.random.default_rng(job.seed)
        files, timings = [], []
        for f in range(job.frames):
            img = scene_image(w, h, f)
            if job.method != "reference":
                img = img * GAIN.get(job.method, 1.0) * (1 + 0.2 * rng.standard_normal(img.shape))
            name = f"frame_{f:04d}.exr"
            write_exr(out / name, np.clip(img, 0, None).astype(np.float32),
                      var=np.full_like(img, 1e-4) if job.method == "reference" else None,
                      attributes={"backend": self.name, "method": job.method, "seed": job.seed, "frame": f})
            files.append(name)
            rays = w * h * (job.spp if job.method == "reference" else 2)
            timings.append({"frame": f, "ms": {"trace": 1.0 + f, "shade": 0.5, "total": 2.0 + f},
                            "rays": {"trace": rays}, "rays_per_pixel": rays / (w * h)})
            time.sleep(self.sleep)
        record = {"backend": self.name, "backend_version": self.version(), "method": job.method,
                  "params": job.params, "seed": job.seed, "spp": job.spp, "frames": job.frames,
                  "resolution": [w, h], "frame_files": files, "scene_hash": "fake",
                  "git_revision": None, "threads": 1, "timings": timings}
        (out / "render.json").write_text(json.dumps(record))
        return RenderResult.load(out)


def get_renderer(name, fail=(), sleep=0.0, crash=()):
    if name != "fake":
        raise KeyError(f"unknown backend {name!r}; backends: fake")
    return FakeRenderer(fail, sleep, crash)


def all_renderers(**kw):
    return {"fake": FakeRenderer(**kw)}


def scene_info(name: str) -> SceneInfo:
    if name == "broken":
        raise ValueError("/World/Broken.points: not a mesh")
    animated = name.startswith("moving")
    return SceneInfo(name=name, path=f"/nonexistent/{name}.usda", scene_hash=f"hash-{name}", frames=4,
                     resolution=(24, 16), animated=animated,
                     methods=["restir", "bitterli2020", "wyman2021", "tokuyoshi2024", "reference"],
                     metrics=["rmspe", "flip", "colour_leak"] + (["temporal_delay"] if animated else []),
                     features=["rect"] + (["animation"] if animated else []),
                     plan={"scene": name, "methods": [{"name": "restir", "reason": "every scene"}],
                           "skipped": [{"kind": "method", "name": "tokuyoshi2024-rgb", "reason": "one colour"}]},
                     plan_text=f"effect plan for {name}")
