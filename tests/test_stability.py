"""Hard cases stay numerically stable, on every backend that is available here (and the Vulkan
backend's ray-query traversal as one more), every method:
no NaN or Inf pixel ever, bounded energy, results that change smoothly under tiny moves, and
1000 frames of temporal reuse without drift."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdRender, UsdShade, Vt

from core.exr import read_exr
from core.params import METHODS
from core.rec709 import luminance
from pipeline.job_scene import attach_interchange
from renderers.base import Job
from renderers.registry import renderers
from scenes import author

RES = (48, 36)


def available_backends():
    out = []
    for name, r in renderers().items():
        ok, _ = r.availability()
        if ok:
            out.append(name)
    return out


# The Vulkan backend's ray-query traversal on the set-up's second lavapipe counts as a backend
# of its own here: its interval ends and offsets meet the same hard cases.
RAY_QUERY = "vulkan-ray-query"
BACKENDS = available_backends() + ([RAY_QUERY] if "vulkan" in available_backends() else [])


@pytest.fixture(autouse=True)
def ray_query_device(request, monkeypatch):
    """For the vulkan-ray-query variant: the ray-query lavapipe alone, and ray query required."""
    callspec = getattr(request.node, "callspec", None)
    if callspec is not None and callspec.params.get("backend") == RAY_QUERY:
        from renderers.vulkan.plugin import RAY_QUERY_LAVAPIPE_ICD

        if not RAY_QUERY_LAVAPIPE_ICD.exists():
            pytest.fail(f"{RAY_QUERY_LAVAPIPE_ICD} is missing: `make setup` unpacks it")
        monkeypatch.setenv("VK_ICD_FILENAMES", str(RAY_QUERY_LAVAPIPE_ICD))
        monkeypatch.setenv("VISREUSE_VULKAN_TRAVERSAL", "ray-query")


def plugin(backend: str):
    return renderers()["vulkan" if backend == RAY_QUERY else backend]


def stage_with_floor(path, resolution=RES):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.Xform.Define(stage, "/World")
    UsdRender.Settings.Define(stage, "/Render/Settings").GetResolutionAttr().Set(Gf.Vec2i(*resolution))
    author.camera(stage, (0, 2.0, 3.0), (0, 0, 0), 50)
    grey = author.material(stage, "grey", (0.5, 0.5, 0.5))
    author.quad(stage, "/World/Floor", (-2, 0, 2), (4, 0, 0), (0, 0, -4), grey)
    return stage


def build(tmp_path, name, add):
    stage = stage_with_floor(tmp_path / f"{name}.usda")
    add(stage)
    stage.GetRootLayer().Save()
    return str(tmp_path / f"{name}.usda")


def spot(stage, path, position, facing, cone_deg, radius=0.02, intensity=2000.0, softness=0.0):
    light = author.sphere_light(stage, path, position, radius, intensity)
    light.AddTransformOp().Set(
        author.frame_matrix((0, 0, 0), facing, up=(0, 0, -1) if abs(facing[1]) > 0.9 else (0, 1, 0))
    )
    api = UsdLux.ShapingAPI.Apply(light.GetPrim())
    api.CreateShapingConeAngleAttr(float(cone_deg))
    api.CreateShapingConeSoftnessAttr(float(softness))
    return light


def sun_dome(stage, path="/World/Sky", sun=(10, 40), size=(32, 64)):
    """A black lat-long map but for one texel 1e6 times brighter than 1: a sun."""
    tex = np.zeros((*size, 3), np.float32)
    tex[sun] = 1e6
    file = Path(stage.GetRootLayer().realPath).with_suffix(".sky.exr")
    oiio.ImageBuf(tex).write(str(file))
    dome = UsdLux.DomeLight.Define(stage, path)
    dome.CreateTextureFileAttr().Set(Sdf.AssetPath(file.name))
    return dome


def dome_and_10k_triangles(stage):
    sun_dome(stage)
    n = 71  # 71 x 71 quads -> 10,082 emissive triangles facing down
    xs = np.linspace(-1.5, 1.5, n + 1)
    pts = [(x, 1.5, z) for z in xs for x in xs]
    idx = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            idx += [a, a + n + 1, a + n + 2, a + 1]
    glow = author.material(stage, "glow", (0, 0, 0), emissive=(0.05, 0.05, 0.05))
    # a sparse emitter sheet: every other quad, so the sun still reaches the floor through it
    keep = [q for q in range(n * n) if (q // n + q % n) % 2 == 0]
    author.mesh(stage, "/World/Emitters", pts, [4] * len(keep), [idx[4 * q + k] for q in keep for k in range(4)], glow)


GLOW_QUADS = 8  # the textured emitter sheet: 8 x 8 quads over a 16 x 16 texture (2 texels a quad)


def black_texel_texture() -> np.ndarray:
    """16 x 16 texels of radiance 3: one quadrant black (the quads inside it, whose bilinear
    footprint sees only black texels, get zero pick weight) and scattered black texels elsewhere
    (sample points of lit triangles whose radiance is 0)."""
    tex = np.full((16, 16, 3), 3.0, np.float32)
    tex[:8, :8] = 0.0
    rng = np.random.default_rng(4)
    tex[rng.integers(8, 16, 12), rng.integers(0, 16, 12)] = 0.0
    return tex


def emissive_texture_black_texels(stage):
    """A sheet of 8 x 8 quads 1.5 m above the floor, facing down, whose emissiveColor is an EXR
    texture (raw) with black texels (black_texel_texture), and a dim fill light."""
    file = Path(stage.GetRootLayer().realPath).with_suffix(".glow.exr")
    oiio.ImageBuf(black_texel_texture()).write(str(file))
    n = GLOW_QUADS
    xs = np.linspace(-1.5, 1.5, n + 1)
    pts = [(x, 1.5, z) for z in xs for x in xs]
    idx = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            idx += [a, a + n + 1, a + n + 2, a + 1]  # normal facing down
    mat = UsdShade.Material.Define(stage, "/World/Looks/glowtex")
    surface = UsdShade.Shader.Define(stage, "/World/Looks/glowtex/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0, 0, 0))
    image = UsdShade.Shader.Define(stage, "/World/Looks/glowtex/Image")
    image.CreateIdAttr("UsdUVTexture")
    image.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(file.name)
    image.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("raw")
    for axis in ("wrapS", "wrapT"):
        image.CreateInput(axis, Sdf.ValueTypeNames.Token).Set("clamp")
    surface.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        image.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    )
    mat.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    sheet = author.mesh(stage, "/World/Glow", pts, [4] * (n * n), idx, mat)
    st = [((x + 1.5) / 3.0, (z + 1.5) / 3.0) for z in xs for x in xs]
    UsdGeom.PrimvarsAPI(sheet).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex).Set(st)
    author.rect_light(stage, "/World/Dim", (0, 2, 0), (0, -1, 0), 3, 3, 0.2)


CASES = {
    # Every candidate's weight 0: the only light is below the floor, facing away.
    "light_behind_surface": lambda s: author.rect_light(s, "/World/L", (0, -0.5, 0), (0, -1, 0), 1, 1, 10),
    # Shading points on a light: a rect light lying in the floor's plane, facing up.
    "shading_point_on_light": lambda s: author.rect_light(s, "/World/L", (0.3, 0.0, 0.2), (0, 1, 0), 0.8, 0.8, 5),
    # Grazing: a light standing on the floor, its normal parallel to it.
    "grazing": lambda s: author.rect_light(s, "/World/L", (0, 0.5, -1), (0, 0, 1), 2, 1, 5),
    # A 1e-4 m light of intensity 1e8 next to a dim large one.
    "tiny_bright_beside_dim": lambda s: (
        author.sphere_light(s, "/World/Tiny", (0.2, 0.3, 0), 1e-4, 1e8),
        author.rect_light(s, "/World/Dim", (0, 2, 0), (0, -1, 0), 3, 3, 0.2),
    ),
    # A black dome but for one texel 1e6 times brighter: the alias table finds it every time.
    "dome_sun_texel": sun_dome,
    # A 1-degree spot cone onto the floor beside a dim fill light.
    "spot_1_degree": lambda s: (
        spot(s, "/World/Spot", (0.2, 1.5, 0.1), (0, -1, 0), 1.0),
        author.rect_light(s, "/World/Dim", (0, 2, 0), (0, -1, 0), 3, 3, 0.2),
    ),
    # A spot whose cone just misses every shading point: 1 m above the floor's edge, aimed along
    # it; the nearest floor point to its axis is atan(1/4) = 14.04 degrees off; the cone is 13.9.
    "spot_cone_just_misses": lambda s: spot(s, "/World/Spot", (-2.0, 1.0, 0.0), (1, 0, 0), 13.9, radius=0.0),
    # A sun dome and 10k emissive triangles in one many-light set.
    "dome_plus_10k_lights": dome_and_10k_triangles,
    # An emissive texture with black texels: zero-power triangles, zero-radiance sample points.
    "emissive_texture_black_texels": emissive_texture_black_texels,
}


def render(backend, scene, method, out, seed=0, frames=3, spp=64, sets=None):
    job = attach_interchange(
        Job(
            scene=scene,
            backend=plugin(backend).name,
            method=method,
            out=str(out),
            params=sets or {},
            seed=seed,
            frames=frames if method != "reference" else 1,
            spp=spp,
        )
    )
    result = plugin(backend).render(job)
    if backend == RAY_QUERY:
        assert result.record["traversal"] == "ray-query", result.record.get("traversal")
    return result


def assert_finite(result):
    for p in result.frames:
        f = read_exr(p)
        assert np.isfinite(f.rgb).all(), f"{p}: NaN/Inf pixel"
        assert (f.rgb >= 0).all()
        assert ((f.aux["vbar"] >= 0) & (f.aux["vbar"] <= 1)).all()
        assert np.isfinite(f.aux["W"]).all()


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_hard_case_is_finite_and_energy_bounded(tmp_path, backend, case):
    scene = build(tmp_path, case, CASES[case])
    ref = render(backend, scene, "reference", tmp_path / "ref", spp=256, seed=99)
    assert_finite(ref)
    ref_mean = read_exr(ref.frames[0]).rgb.mean()
    for method in METHODS:
        if method == "reference":
            continue
        result = render(backend, scene, method, tmp_path / method)
        assert_finite(result)
        mean = read_exr(result.frames[-1]).rgb.mean()
        if ref_mean == 0:
            assert mean == 0, f"{method}: light where the reference has none"
        else:
            # Bounded energy: one frame of a consistent method within a pinned factor of the
            # reference's mean (the biased ones darken by at most this much here).
            assert 0.25 * ref_mean < mean < 4 * ref_mean, f"{method}: mean {mean} vs reference {ref_mean}"


def empty_scene(tmp_path) -> str:
    """A camera and lights, nothing to hit."""
    stage = Usd.Stage.CreateNew(str(tmp_path / "empty.usda"))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.Xform.Define(stage, "/World")
    UsdRender.Settings.Define(stage, "/Render/Settings").GetResolutionAttr().Set(Gf.Vec2i(*RES))
    author.camera(stage, (0, 0, 5.0), (0, 0, 0), 50)  # the centre ray passes the world origin
    author.sphere_light(stage, "/World/L", (0, 0, 0), 0.5, 10)
    author.rect_light(stage, "/World/R", (0, 2, 0), (0, -1, 0), 1, 1, 5)
    stage.GetRootLayer().Save()
    return str(tmp_path / "empty.usda")


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_scene_without_geometry_renders_black(tmp_path, backend):
    """No traversal of an empty tree, no empty array: every method gives black and no shadow ray."""
    scene = empty_scene(tmp_path)
    for method in METHODS:
        result = render(backend, scene, method, tmp_path / method, spp=16)
        assert_finite(result)
        assert all(read_exr(p).rgb.max() == 0 for p in result.frames), method
        assert all(t["shadow_rays"] == 0 for t in result.record["timings"]), method


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method", ["restir", "tokuyoshi2024", "tokuyoshi2024-rgb", "reference"])
def test_a_tiny_move_changes_the_image_a_little(tmp_path, backend, method):
    """Same seed, the light moved by 1e-5 m: the same random numbers land on almost the same
    points, so the image moves by a tiny amount (visibility may flip in a few pixels)."""
    images = []
    for i, dx in enumerate((0.0, 1e-5)):
        scene = build(
            tmp_path,
            f"move{i}",
            lambda s, dx=dx: (
                author.rect_light(s, "/World/L", (dx, 1.5, 0), (0, -1, 0), 1, 1, 10),
                author.boxes(s, "/World/Blocker", [((0.2, 0.5, 0.3), (0.4, 0.4, 0.4), 0)], author.material(s, "w")),
            ),
        )
        images.append(read_exr(render(backend, scene, method, tmp_path / f"m{i}", seed=4).frames[-1]).rgb)
    a, b = (luminance(x) for x in images)
    assert np.abs(a - b).mean() < 1e-3 * a.mean()
    assert (np.abs(a - b) > 0.05 * a.mean()).mean() < 0.01


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_thousand_frames_of_temporal_reuse_do_not_drift(tmp_path, backend):
    """M_cap holds the history: W stays finite, Vbar in [0, 1], and the mean of the late frames
    matches the early ones within their frame-to-frame spread."""
    scene = build(
        tmp_path,
        "long",
        lambda s: (
            author.rect_light(s, "/World/L", (0, 1.5, 0), (0, -1, 0), 1, 1, 10),
            author.boxes(s, "/World/Blocker", [((0.2, 0.5, 0.3), (0.4, 0.4, 0.4), 0)], author.material(s, "w")),
        ),
    )
    job = attach_interchange(
        Job(
            scene=scene,
            backend=plugin(backend).name,
            method="tokuyoshi2024",
            out=str(tmp_path / "long"),
            seed=1,
            frames=1000,
            resolution=(24, 18),
        )
    )
    result = plugin(backend).render(job)
    assert backend != RAY_QUERY or result.record["traversal"] == "ray-query"
    means = []
    for p in result.frames:
        f = read_exr(p)
        assert np.isfinite(f.rgb).all() and np.isfinite(f.aux["W"]).all()
        assert ((f.aux["vbar"] >= 0) & (f.aux["vbar"] <= 1)).all()
        # temporal: min(M_prev, m_cap) + 1; spatial adds one neighbour of the same bound.
        assert f.aux["M"].max() <= (20 + 1) * (1 + 1)
        means.append(f.rgb.mean())
    means = np.array(means)
    early, late = means[50:300], means[-250:]
    spread = np.sqrt(early.var(ddof=1) / len(early) + late.var(ddof=1) / len(late))
    # Frames are correlated through reuse: allow 6 naive standard errors.
    assert abs(late.mean() - early.mean()) < 6 * spread + 1e-6


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_hundred_thousand_lights(tmp_path, backend):
    """100k emissive triangles: light sampling stays O(1) a sample, the image stays finite."""

    def add(stage):
        n = 224  # 224 x 224 quads -> 100,352 triangles
        xs = np.linspace(-1.5, 1.5, n + 1)
        pts, idx = [], []
        for j in range(n + 1):
            for i in range(n + 1):
                pts.append((xs[i], 1.2, xs[j]))
        for j in range(n):
            for i in range(n):
                a = j * (n + 1) + i
                idx += [a, a + n + 1, a + n + 2, a + 1]  # normal facing down
        glow = author.material(stage, "glow", (0, 0, 0), emissive=(2.0, 2.0, 2.0))
        author.mesh(stage, "/World/Emitters", pts, [4] * (n * n), idx, glow)

    scene = build(tmp_path, "100k", add)
    result = render(backend, scene, "tokuyoshi2024", tmp_path / "o", frames=2)
    assert_finite(result)
    assert read_exr(result.frames[-1]).rgb.mean() > 0


def test_the_cone_that_just_misses_would_light_the_floor_a_little_wider(tmp_path):
    """The 'spot_cone_just_misses' case is a near miss, not a light aimed away: 0.3 degrees wider,
    the same spot lights the floor's far edge (Embree reference, exact for a point spot)."""
    means = {}
    for cone in (13.9, 14.2):
        scene = build(
            tmp_path,
            f"cone{cone}",
            lambda s, cone=cone: spot(s, "/World/Spot", (-2.0, 1.0, 0.0), (1, 0, 0), cone, radius=0.0),
        )
        means[cone] = read_exr(render("embree", scene, "reference", tmp_path / f"r{cone}", spp=4).frames[0]).rgb.max()
    assert means[13.9] == 0 and means[14.2] > 0


# Mitsuba expands instance tables to copies in Python (100k shapes), out of this suite's time;
# the native backends load the table as it is (Embree instances it, Vulkan copies in C++).
NATIVE = [b for b in BACKENDS if b != "mitsuba"]
SEEDS = 4  # restir seeds of the 100k-instance case


@pytest.mark.parametrize("backend", NATIVE)
def test_a_hundred_thousand_instances(tmp_path, backend):
    """A PointInstancer of 100k small boxes on the floor (sub-pixel: 4 mm boxes 6 mm apart),
    every method: finite, bounded by the reference as the hard cases are, and restir (unbiased)
    unbiased: r_s = sum lum(seed s) / sum lum(reference) - 1 over SEEDS seeds against 0, with
    se^2 = var(r) / n + var(e), var(e) the reference's own (its var channel), at ALPHA 0.01."""
    from core.rec709 import REC709
    from pipeline.analysis.significance import one_sample

    def add(stage):
        n = 100_000
        rng = np.random.default_rng(7)
        pi = UsdGeom.PointInstancer.Define(stage, "/World/Scatter")
        grey = author.material(stage, "w", (0.8, 0.8, 0.8))
        author.boxes(stage, "/World/Scatter/Protos/Box", [((0, 0.002, 0), (0.004, 0.004, 0.004), 0)], grey)
        pi.GetPrototypesRel().SetTargets(["/World/Scatter/Protos/Box"])
        pi.GetProtoIndicesAttr().Set(Vt.IntArray.FromNumpy(np.zeros(n, np.int32)))
        pts = np.c_[rng.uniform(-1.9, 1.9, n), np.zeros(n), rng.uniform(-1.9, 1.9, n)].astype(np.float32)
        pi.GetPositionsAttr().Set(Vt.Vec3fArray.FromNumpy(pts))
        author.rect_light(stage, "/World/L", (0, 1.5, 0), (0, -1, 0), 1, 1, 10)

    scene = build(tmp_path, "instances", add)
    jobs = [
        attach_interchange(
            Job(
                scene=scene,
                backend=plugin(backend).name,
                method=m,
                out=str(tmp_path / f"{m}-{s}"),
                seed=s,
                frames=1 if m == "reference" else 2,
                spp=64,
                resolution=(24, 18),
            )
        )  # small: lavapipe traverses 100k
        for m, s in [("reference", 99)]
        + [(m, 0) for m in METHODS if m != "reference"]
        + [("restir", s) for s in range(1, SEEDS)]
    ]
    results = {(j.method, j.seed): r for j, r in plugin(backend).render_many(jobs)}
    for key, result in results.items():
        assert not isinstance(result, Exception), f"{key}: {result}"
        assert backend != RAY_QUERY or result.record["traversal"] == "ray-query"
        assert_finite(result)
    ref = read_exr(results["reference", 99].frames[0])
    total = float(luminance(ref.rgb.astype(np.float64)).sum())
    assert total > 0
    for (method, _), result in results.items():
        mean = read_exr(result.frames[-1]).rgb.mean()
        assert 0.25 * ref.rgb.mean() < mean < 4 * ref.rgb.mean(), f"{method}: mean {mean} vs reference {ref.rgb.mean()}"
    r = {
        s: float(luminance(read_exr(results["restir", s].frames[-1]).rgb.astype(np.float64)).sum()) / total - 1
        for s in range(SEEDS)
    }
    d = one_sample(r).with_common_error((ref.var.astype(np.float64) @ REC709**2).sum() / total**2)
    assert d.p >= 0.01, f"restir biased on 100k instances: mean r {d.mean:+.4f} +- {d.stderr:.4f} (p {d.p:.2g})"


def test_the_black_texel_case_has_zero_power_triangles_and_black_sample_points(tmp_path):
    """The case does what it claims: textured triangle records, some with zero pick weight (all
    of whose footprint is black) and lit ones that contain black texels."""
    from core.emitters import FIELDS, emitter_records
    from pipeline.usd.loader import load_scene

    scene = load_scene(build(tmp_path, "glow", emissive_texture_black_texels))
    records = emitter_records(scene, 0)
    textured = records[records[:, FIELDS["textured"]] == 1]
    assert len(textured) == 2 * GLOW_QUADS**2
    power = textured[:, FIELDS["power"]]
    assert (power == 0).sum() >= 8 and (power > 0).sum() >= 100, power
    assert not {"emissive texture", "emissive texture without coordinates"} & {a["kind"] for a in scene.approximations}


def test_black_texels_leave_restir_unbiased(tmp_path):
    """Embree restir on the black-texel case, 12 seeds, whole-image luminance against one
    reference (tests/test_unbiasedness.py's statistic: r_s = sum lum / sum lum(ref) - 1, its
    standard error with the reference's own error, two-sided t at 1%). A zero pick weight on a
    triangle that emits somewhere would darken the image by that triangle's share (>= 1% here:
    each lit quad is ~2% of the sheet's power), which the 1% minimum detectable effect catches."""
    from core.rec709 import REC709
    from pipeline.analysis.significance import minimum_detectable_effect, one_sample

    scene = build(tmp_path, "glow", emissive_texture_black_texels)
    ref = read_exr(render("embree", scene, "reference", tmp_path / "ref", spp=1024, seed=500).frames[0])
    total = luminance(ref.rgb.astype(np.float64)).sum()
    ref_var = (ref.var.astype(np.float64) @ REC709**2).sum() / total**2
    r = {}
    for s in range(12):
        frame = read_exr(render("embree", scene, "restir", tmp_path / f"r{s}", seed=s, frames=2).frames[-1])
        r[s] = luminance(frame.rgb.astype(np.float64)).sum() / total - 1
    d = one_sample(r).with_common_error(ref_var)
    assert minimum_detectable_effect(d.stderr, d.df, 0.01) <= 0.01, d.describe()
    assert d.p >= 0.01, f"restir on black texels: whole-image bias {d.describe()}"
