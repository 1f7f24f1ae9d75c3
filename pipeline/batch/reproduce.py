"""Render every job of a manifest again, into a fresh folder, and say per job whether the
images are the same.

Verdicts: "bitwise" (every frame's pixel hash equal: expected on the same backend build and
machine; docs/architecture.md "Determinism"), "statistical" (the hashes differ but every frame is shown to
agree: see `frames_agree`), "differs", "undecided" (the images are too noisy to show either:
not a reproduction), "failed" (the render failed now), "not run" (the job was not ok in the
manifest: there is nothing to compare with).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from core import provenance
from core.exr import read_exr
from pipeline.analysis.image_difference import mean_difference
from pipeline.metrics.ztest import block_ztest

from . import manifest as manifest_mod
from .jobs import PlannedJob, clear_partial
from .scenes import SceneInfo

# Two renders of one job agree ("statistical") when their whole-image means are shown to lie
# within +-MARGIN of each other (TOST at ALPHA, the standard error from the images' own
# variance: pipeline/analysis/image_difference.py); they differ when the difference is
# significant at ALPHA, or a reference's block fails the Z-test; else undecided. A fixed
# tolerance would pass a real 4% change in a noisy image and fail a converged one by noise.
MARGIN = 0.01
ALPHA = 0.01
# Family-wise false-alarm rate of the block Z-test over one frame's blocks (references).
ZTEST_ALPHA = 0.01
ZTEST_BLOCK = 8


@dataclass
class JobCheck:
    key: str
    scene: str
    backend: str
    method: str
    seed: int
    verdict: str
    detail: str = ""


@dataclass
class Reproduction:
    checks: list[JobCheck]
    warnings: list[str]
    out: Path

    @property
    def ok(self) -> bool:
        return not any(c.verdict in ("differs", "undecided", "failed") for c in self.checks)


def planned_job(entry: dict, out_root: Path) -> PlannedJob:
    """A manifest job as the executors take it; the key and folder are the manifest's."""
    from renderers.base import Job

    from .jobs import job_dir

    resolution = tuple(entry["resolution"]) if entry.get("resolution") else None
    job = Job(
        scene=entry["scene_path"],
        backend=entry["backend"],
        method=entry["method"],
        out=str(job_dir(out_root, entry["key"])),
        params=entry["params"],
        seed=entry["seed"],
        frames=entry["frames"],
        spp=entry["spp"],
        resolution=resolution,
    )
    info = SceneInfo(
        name=entry["scene"],
        path=entry["scene_path"],
        scene_hash=entry["scene_hash"],
        frames=entry["frames"] or 1,
        resolution=resolution or (0, 0),
    )
    return PlannedJob(job, entry["key"], info, entry.get("backend_version"), entry.get("reference_key"))


def frames_agree(old, new, margin: float = MARGIN) -> tuple[str, str]:
    """old, new: read_exr Frames of one frame -> ("statistical" | "differs" | "undecided", why).
    With variance channels in both (references) a per-block Z-test of new against old (variance
    the sum of both) can also find a local difference."""
    if old.rgb.shape != new.rgb.shape:
        return "differs", f"size {old.rgb.shape[1]}x{old.rgb.shape[0]} -> {new.rgb.shape[1]}x{new.rgb.shape[0]}"
    if not (np.isfinite(new.rgb).all()):
        return "differs", "non-finite pixels"
    with_var = old.var is not None and new.var is not None
    if with_var:
        block = max(1, min(ZTEST_BLOCK, *old.rgb.shape[:2]))
        for c, name in enumerate("RGB"):
            r = block_ztest(
                new.rgb[None, ..., c],
                old.rgb[..., c],
                old.var[..., c] + new.var[..., c],
                block=block,
                alpha=ZTEST_ALPHA,
            )
            if r.passed_fraction < 1.0:
                return "differs", f"block Z-test {name}: |z| {r.worst:.2f} > {r.threshold:.2f}"
    d = mean_difference(new.rgb, old.rgb, new.var if with_var else None, old.var if with_var else None)
    what = f"mean rel. diff {d.describe()}"
    if d.seeds >= 2 and d.tost_p(margin) < ALPHA:
        return "statistical", f"{what}, within ±{margin:.0%}"
    if d.seeds >= 2 and d.p < ALPHA:
        return "differs", what
    return "undecided", f"{what}: neither within ±{margin:.0%} nor different (detectable: ±{d.mde(ALPHA):.1%})"


def compare(entry: dict, new_files: list[Path], margin: float = MARGIN) -> tuple[str, str]:
    new_hashes = manifest_mod.frame_hashes(new_files)
    if new_hashes == entry["pixel_sha256"]:
        return "bitwise", ""
    if len(new_hashes) != len(entry["pixel_sha256"]):
        return "differs", f"{len(entry['pixel_sha256'])} frames -> {len(new_hashes)}"
    old_files = [Path(entry["out"]) / f for f in entry["frame_files"]]
    if not all(f.is_file() for f in old_files):
        return "differs", f"pixel hashes differ and the manifest's images are gone ({entry['out']})"
    verdicts = []
    for f, (old_f, new_f) in enumerate(zip(old_files, new_files)):
        verdict, detail = frames_agree(read_exr(old_f), read_exr(new_f), margin)
        if verdict == "differs":
            return "differs", f"frame {f}: {detail}"
        verdicts.append((verdict, f"frame {f}: {detail}"))
    undecided = [d for v, d in verdicts if v == "undecided"]
    return ("undecided", undecided[0]) if undecided else ("statistical", verdicts[-1][1])


def environment_warnings(m: dict, get_renderer: Callable) -> list[str]:
    """What differs from where the manifest was made (each can explain a non-bitwise result)."""
    from .scenes import load_scene_info

    out = []
    here = {"git revision": provenance.git_revision(), "host": provenance.host()}
    for what, now in here.items():
        was = m.get(what.replace(" ", "_"))
        if was != now:
            out.append(f"{what} differs: manifest {was}, here {now}")
    for backend, was in sorted((m.get("backend_versions") or {}).items()):
        try:
            now = get_renderer(backend).version()
        except Exception as e:  # a missing backend fails its jobs; say why here once
            now = f"unavailable ({e})"
        if was != now:
            out.append(f"backend {backend} version differs: manifest {was}, here {now}")
    pkgs_now = provenance.package_versions()
    changed = [
        f"{k} {v} -> {pkgs_now.get(k)}"
        for k, v in sorted(m.get("package_versions", {}).items())
        if pkgs_now.get(k) != v
    ]
    if changed:
        out.append("package versions differ: " + ", ".join(changed))
    for name, s in sorted(m.get("scenes", {}).items()):
        if manifest_mod.file_sha256(s["path"]) != s["usda_sha256"]:
            out.append(f"scene {name}: {s['path']} differs from the manifest's (sha256)")
        try:
            if load_scene_info(s["path"]).scene_hash != s["scene_hash"]:
                out.append(f"scene {name}: scene IR hash differs from the manifest's")
        except Exception as e:
            out.append(f"scene {name}: cannot load {s['path']}: {e}")
    return out


def reproduce(
    manifest_path: str | Path,
    out_root: str | Path,
    *,
    executor=None,
    get_renderer: Callable | None = None,
    margin: float = MARGIN,
) -> Reproduction:
    from renderers import registry
    from renderers.base import RenderResult

    from .executor import LocalExecutor

    get_renderer = get_renderer or registry.get
    m = manifest_mod.load(manifest_path)
    out_root = Path(out_root)
    warnings = environment_warnings(m, get_renderer)
    entries = {e["key"]: e for e in m["jobs"]}
    checks, runnable = [], []
    for e in m["jobs"]:
        if e["status"] != "ok":
            checks.append(
                JobCheck(
                    e["key"],
                    e["scene"],
                    e["backend"],
                    e["method"],
                    e["seed"],
                    "not run",
                    f"{e['status']} in the manifest",
                )
            )
            continue
        p = planned_job(e, out_root)
        clear_partial(p.job.out)  # a fresh render, never a cached one from an earlier reproduce
        runnable.append(p)
    executor = executor or LocalExecutor(1, get_renderer=get_renderer, progress=False)
    for o in executor.map(runnable):
        e = entries[o.planned.key]
        if o.status != "ok":
            verdict, detail = "failed", o.reason
        else:
            try:
                verdict, detail = compare(e, RenderResult.load(o.planned.job.out).frames, margin)
            except Exception as ex:  # an unreadable image is this job's failure, not the command's
                verdict, detail = "failed", f"{type(ex).__name__}: {ex}"
        checks.append(JobCheck(e["key"], e["scene"], e["backend"], e["method"], e["seed"], verdict, detail))
    order = {k: i for i, k in enumerate(entries)}
    checks.sort(key=lambda c: order[c.key])
    result = Reproduction(checks, warnings, out_root)
    out_root.mkdir(parents=True, exist_ok=True)
    (out_root / "reproduce.json").write_text(
        json.dumps(
            {
                "manifest": str(manifest_path),
                "warnings": warnings,
                "ok": result.ok,
                "jobs": [asdict(c) for c in checks],
            },
            indent=1,
        )
    )
    return result


def format_table(checks: list[JobCheck]) -> str:
    rows = [("key", "scene", "backend", "method", "seed", "result", "detail")]
    rows += [(c.key[:12], c.scene, c.backend, c.method, str(c.seed), c.verdict, c.detail) for c in checks]
    widths = [max(len(r[i]) for r in rows) for i in range(6)]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(r[:6], widths)) + "  " + r[6] for r in rows)
