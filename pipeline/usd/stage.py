"""Opening a stage and the stage-wide conventions: frames, upAxis, metersPerUnit, transforms.

Everything the other usd_* modules need about time and space goes through `StageContext`, so
every prim's to_world is computed the same way (USD row-vector Gf -> IR column-vector, then
the stage's axis/unit correction left-multiplied).
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
import threading
from collections import Counter
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Tf, Usd, UsdGeom

from core.ir import SceneError

# Z-up -> Y-up: a rotation of -90 degrees about +X, (x, y, z) -> (x, z, -y); right-handed, det 1.
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def open_stage(path: str | Path) -> Usd.Stage:
    """Usd.Stage.Open with every failure mode turned into a SceneError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(str(path), None, "no such file")
    try:
        stage = Usd.Stage.Open(str(path))
    except Tf.ErrorException as e:
        raise SceneError(str(path), None, f"cannot open stage: {_first_line(str(e))}") from None
    if stage is None:
        raise SceneError(str(path), None, "cannot open stage")
    return stage


def _first_line(text: str) -> str:
    """USD's parser message without its C++ location prefix (the file and line stay)."""
    text = re.sub(r"Error in '[^']*' at line \d+ in file \S+ : ", "", text)
    lines = [l.strip() for l in text.strip().splitlines() if l.strip()]
    # the parser's line (file:line:col: what) says more than "Failed to open layer"
    return (lines[0] if lines else "unknown error").strip("'")[:400]


class UsdDiagnostics:
    """USD's own warnings (unresolved assets, missing plugins) captured while a stage loads,
    summarised once as a note in Scene.approximations instead of printed line by line."""

    def __init__(self):
        self.lines: list[str] = []

    def summary(self) -> list[tuple[str, int]]:
        """(warning with prim/asset paths elided, how many) most frequent first: the same
        warning about another prim or asset is the same kind of warning."""
        lines = [re.sub(r"^Warning: in \S+ at line \d+ of \S+ -- ", "", l.strip()) for l in self.lines if l.strip()]
        return Counter(_shape(l) for l in lines).most_common()

    def record(self, ctx: StageContext) -> None:
        common = self.summary()
        if not common:
            return
        total = sum(n for _, n in common)
        shown = "; ".join(f"{text[:160]!r} x{n}" for text, n in common[:3])
        # a note, not an approximation of ours: --strict does not refuse it
        ctx.approximations["USD warnings"] = {
            "kind": "USD warnings",
            "prims": [ctx.path],
            "count": total,
            "note": True,
            "what": f"{total} line(s) of USD diagnostics, {len(common)} distinct: {shown}",
        }


def _shape(line: str) -> str:
    """A diagnostic with its prim paths, asset paths and addresses elided."""
    line = re.sub(r"<[^<>]*>", "<...>", line)
    line = re.sub(r"@[^@]*@", "@...@", line)
    return re.sub(r"0x[0-9a-fA-F]+", "0x...", line)


# fd 2 is per process: loads in several threads of one process (a Dask worker's threads)
# take turns, or one would restore the other's temporary file as stderr.
_FD2 = threading.Lock()


@contextmanager
def usd_diagnostics():
    """Route file descriptor 2 (where USD's C++ diagnostics go) to a temporary file."""
    with _FD2:
        yield from _redirected_fd2()


def _redirected_fd2():
    diagnostics = UsdDiagnostics()
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        failed = False
        try:
            yield diagnostics
        except BaseException:
            failed = True
            raise
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            diagnostics.lines = tmp.read().decode(errors="replace").splitlines()
            if failed and diagnostics.lines:  # they may explain the error: show them, briefly
                for shape, n in diagnostics.summary()[:3]:
                    print(f"USD: {shape[:300]} (x{n})", file=sys.stderr)


# X-up -> Y-up: +90 degrees about +Z, (x, y, z) -> (-y, x, z); right-handed, det 1.
X_UP_TO_Y_UP = np.array([[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def authored_up_axis(stage: Usd.Stage) -> str:
    """The layer's upAxis as authored ("X" too, which UsdGeom's API reports as its fallback)."""
    up = stage.GetMetadata("upAxis")
    return str(up) if up else str(UsdGeom.GetStageUpAxis(stage))


def stage_matrix(stage: Usd.Stage) -> np.ndarray:
    """4x4 (column-vector) taking the stage's world (its upAxis, its units) to Y-up metres.
    upAxis "X" (outside UsdGeom's Y | Z, but exported by some DCCs) is rotated onto +Y too; the
    loader records it."""
    path = stage.GetRootLayer().identifier
    up = authored_up_axis(stage)
    rotate = {"Z": Z_UP_TO_Y_UP, "Y": np.eye(4), "X": X_UP_TO_Y_UP}.get(up)
    if rotate is None:
        raise SceneError(path, "upAxis", f"{up!r} is none of X, Y, Z")
    mpu = UsdGeom.GetStageMetersPerUnit(stage)
    if not np.isfinite(mpu) or mpu <= 0:
        raise SceneError(path, "metersPerUnit", f"{mpu!r} is not a positive number")
    scale = np.diag([mpu, mpu, mpu, 1.0])
    return scale @ rotate


def frame_times(stage: Usd.Stage) -> tuple[list[Usd.TimeCode], float]:
    """The time codes of the frames and the frames per second.

    A stage with an authored range gives start..end inclusive, one frame every
    timeCodesPerSecond / framesPerSecond time codes; without one it is a single frame at Default.
    """
    path = stage.GetRootLayer().identifier
    fps = float(stage.GetFramesPerSecond())
    tcps = float(stage.GetTimeCodesPerSecond())
    if not (np.isfinite(fps) and fps > 0):
        raise SceneError(path, "framesPerSecond", f"{fps!r} is not a positive number")
    if not (np.isfinite(tcps) and tcps > 0):
        raise SceneError(path, "timeCodesPerSecond", f"{tcps!r} is not a positive number")
    if not stage.HasAuthoredTimeCodeRange():
        return [Usd.TimeCode.Default()], fps
    start, end = stage.GetStartTimeCode(), stage.GetEndTimeCode()
    if end < start:
        raise SceneError(path, "endTimeCode", f"end {end} is before start {start}")
    step = tcps / fps
    count = int(np.floor((end - start) / step + 1e-9)) + 1
    return [Usd.TimeCode(start + k * step) for k in range(count)], fps


def _distinct(values):
    """Hashable forms of attribute values (Gf vectors and asset paths as their text)."""
    for v in values:
        try:
            hash(v)
            yield v
        except TypeError:
            yield repr(v)


def gf_to_column(matrix) -> np.ndarray:
    """Gf.Matrix4d (row-vector: p @ M, translation in the last row) -> IR column-vector 4x4."""
    return np.array(matrix, dtype=np.float64).reshape(4, 4).T


@dataclass
class StageContext:
    stage: Usd.Stage
    path: str
    times: list[Usd.TimeCode]
    fps: float
    to_ir: np.ndarray  # stage world -> IR world (Y-up metres)
    meters_per_unit: float
    _caches: list[UsdGeom.XformCache] = field(default_factory=list)
    strict: bool = False  # --strict: every approximation is an error instead
    approximations: dict[str, dict] = field(default_factory=dict)  # kind -> record
    textures: list = field(default_factory=list)  # ir.Texture, indexed by Mesh.albedo_texture
    cache: dict = field(default_factory=dict)  # per-load memo (looks, textures, prototypes)

    @classmethod
    def create(cls, stage: Usd.Stage, path: str, strict: bool = False) -> StageContext:
        times, fps = frame_times(stage)
        ctx = cls(
            stage,
            path,
            times,
            fps,
            stage_matrix(stage),
            float(UsdGeom.GetStageMetersPerUnit(stage)),
            [UsdGeom.XformCache(t) for t in times],
            strict=strict,
        )
        if authored_up_axis(stage) == "X":
            ctx.approximate("upAxis X", path, 'upAxis "X" (not a UsdGeom value) is rotated so that +X is up', "upAxis")
        return ctx

    def approximate(self, kind: str, prim: str, what: str, attribute: str | None = None, count: int = 1) -> None:
        """Record that `prim` is not honoured exactly; `what` says how it is rendered instead
        (one sentence, the same for every prim of this `kind`). Under --strict it is refused.

        As a Hydra render delegate does: render what can be rendered, say what was approximated.
        """
        if self.strict:
            raise SceneError(prim, attribute, f"approximated: {what} (refused by --strict)")
        entry = self.approximations.setdefault(kind, {"kind": kind, "what": what, "prims": [], "count": 0})
        if prim not in entry["prims"]:
            entry["prims"].append(prim)
        entry["count"] += count

    @property
    def t0(self) -> Usd.TimeCode:
        return self.times[0]

    def to_world(self, prim: Usd.Prim) -> np.ndarray:
        """(F, 4, 4) local -> IR world for every frame."""
        out = np.empty((len(self.times), 4, 4))
        for f, cache in enumerate(self._caches):
            out[f] = self.to_ir @ gf_to_column(cache.GetLocalToWorldTransform(prim))
        if not np.all(np.isfinite(out)):
            raise SceneError(str(prim.GetPath()), "xformOpOrder", "transform is not finite")
        return out

    def value(self, prim: Usd.Prim, attr, name: str | None = None):
        """An attribute's value at the first frame. A time-sampled light, camera or material
        input is recorded: the IR holds one value of it for every frame (xforms and points are
        per frame)."""
        name = name or attr.GetName()
        if attr.ValueMightBeTimeVarying() and len(set(_distinct(attr.Get(t) for t in self.times))) > 1:
            self.approximate(
                "animated input",
                str(prim.GetPath()),
                "a time-sampled light, camera or material input keeps its first frame's value for every frame",
                name,
            )
        return attr.Get(self.t0)

    def first_frame_value(self, prim: Usd.Prim, attr, name: str | None = None):
        """A geometry attribute's value at the first frame; animation of it is recorded (the IR
        deforms points per frame, pipeline/usd/mesh.points_per_frame, but not topology or
        primvars)."""
        if attr.ValueMightBeTimeVarying():
            self.approximate(
                "time-sampled geometry",
                str(prim.GetPath()),
                "time-sampled topology/primvars: the first frame's value is used for every frame",
                name or attr.GetName(),
            )
        return attr.Get(self.t0)
