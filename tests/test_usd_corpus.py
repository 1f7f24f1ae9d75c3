"""Public USD stages as their authors published them (tests/corpus, sources and licences in
tests/corpus/SOURCES.md): renderer test scenes exported from DCCs, OpenUSD's imaging and UsdLux
test environments, working-group assets. `scenes check` answers each in one line, never a
traceback, and gives what STAGES pins today, so a regression on real input fails here by the
stage's name. A stage without a camera or a light is refused with the `visreuse scenes shot`
hint, and the shot made of it passes `scenes check`.

Adding a stage: copy it (and the layers and textures it composes) unchanged under
tests/corpus/<source>/<its path in the source>, list every file in SOURCES.md (repository, path,
commit, licence, git blob), and pin what it gives in STAGES.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import pytest
from command_line import run_command
from pxr import Usd

CORPUS = Path(__file__).resolve().parent / "corpus"
SHOT_HINT = "visreuse scenes shot"

# stage (under tests/corpus) -> what `scenes check` gives today:
#   ("ok", lights, approximation kinds)       loads; its light count and the kinds recorded
#   ("refused", text)                          one FAIL line containing text (the prim named)
#   ("shot", lights, approximation kinds)     refused with the `scenes shot` hint; the shot made
#                                              of it loads with these lights and kinds
STAGES: dict[str, tuple] = {
    "arnold-usd/testsuite/test_0181/data/test.usda": (
        "ok",
        3,
        {
            "authored normals",
            "material without UsdPreviewSurface",
            "shadow linking",
            "unknown prim type",
        },
    ),
    "arnold-usd/testsuite/test_0211/data/test.usda": (
        "ok",
        1,
        {
            "authored normals",
            "material without UsdPreviewSurface",
            "pixel aspect ratio",
            "subdivision surface",
            "unknown prim type",
        },
    ),
    "arnold-usd/testsuite/test_14028/data/test.usda": (
        "ok",
        1,
        {"authored normals", "material without UsdPreviewSurface"},
    ),
    "arnold-usd/testsuite/test_1483/data/test.usda": ("ok", 1, {"authored normals", "metallic ignored"}),
    "arnold-usd/testsuite/test_1654/data/test.usda": (
        "ok",
        1,
        {"implicit surface tessellated", "motion blur", "point instancer (instanced)", "unknown prim type"},
    ),
    "arnold-usd/testsuite/test_1730/data/test.usda": (
        "ok",
        2,
        {"implicit surface tessellated", "motion blur", "unknown prim type"},
    ),
    "arnold-usd/testsuite/test_1939/data/scene.usda": ("shot", 5, {"cylinder light tessellated"}),
    # PointInstancers with empty or malformed positions: refused (broken data), the prim named
    "arnold-usd/testsuite/test_2129/data/test.usda": (
        "refused",
        "/InstancerAttrNotAuth.positions: frame 0: 0 instance",
    ),
    "arnold-usd/testsuite/test_2145/data/test.usda": (
        "ok",
        1,
        {"authored normals", "material without UsdPreviewSurface"},
    ),
    # the CylinderLight is an emissive tube (a mesh), so no IR light
    "arnold-usd/testsuite/test_2439.1/data/cylinder.usda": (
        "ok",
        0,
        {"animated input", "cylinder light tessellated", "displacement ignored", "useSpecularWorkflow ignored"},
    ),
    "arnold-usd/testsuite/test_2439.12/data/sphere.usda": (
        "ok",
        1,
        {"animated input", "displacement ignored", "useSpecularWorkflow ignored"},
    ),
    # topology time-sampled only and no time range: read at the default time, the mesh is empty
    "openusd/pxr/usd/usdLux/testenv/testUsdLuxLightListAPI/torch.usda": (
        "shot",
        1,
        {"camera sees no geometry", "empty mesh"},
    ),
    "openusd/pxr/usd/usdLux/testenv/testUsdLuxLinkingAPI/linking_example.usda": (
        "shot",
        8,
        {"implicit surface tessellated", "light filter"},
    ),
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLAnimatedCamera/cameraMoving.usda": ("shot", 1, set()),
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLAnimatedLights/lightMoving.usda": (
        "shot",
        1,
        {"implicit surface tessellated", "useSpecularWorkflow ignored"},
    ),
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLDomeLight/domeLightZup.usda": (
        "ok",
        1,
        {"implicit surface tessellated"},
    ),
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLDomeLight/multiDomeLights.usda": (
        "ok",
        2,
        {"implicit surface tessellated", "missing dome texture"},
    ),
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLFraming/framing.usda": (
        "ok",
        1,
        {"depth of field", "implicit surface tessellated"},
    ),
    # its MaterialX reference needs the usdMtlx plugin, which usd-core lacks: a USD warning
    "openusd/pxr/usdImaging/usdImagingGL/testenv/testUsdImagingGLMaterialXBasic/mxLights.usda": (
        "shot",
        3,
        {"USD warnings", "implicit surface tessellated"},
    ),
    "usd-wg-assets/full_assets/Vehicles/USD_Mini_Car_Kit/assets/vehicles/sedan/asset/sedanFullAsset.usda": (
        "shot",
        1,
        {"authored normals", "displacement ignored", "texture without coordinates"},
    ),
    "usd-wg-assets/test_assets/TextureCoordinateTest/TextureCoordinateTest.usda": ("shot", 1, {"authored normals"}),
    "usd-wg-assets/test_assets/foundation/stage_composition/payload/payload_parent_folder.usda": (
        "shot",
        1,
        {"implicit surface tessellated"},
    ),
    "usd-wg-assets/test_assets/foundation/stage_configuration/metersPerUnit/metersPerUnit_mix.usda": (
        "shot",
        1,
        {"implicit surface tessellated"},
    ),
    "usd-wg-assets/test_assets/foundation/stage_configuration/upAxis/upAxis_X.usda": (
        "shot",
        1,
        {"implicit surface tessellated", "upAxis X"},
    ),
}

KIND = re.compile(r"^\s+(?:approximated|note): (.+?) x\d+ \(")
LIGHTS = re.compile(r"^ok   .*: \d+ frame\(s\), \d+ mesh\(es\), (\d+) light\(s\), \d+x\d+$")


def _check(path, capsys, *flags) -> tuple[int, str]:
    status = run_command("scenes", "check", path, *flags)
    out = capsys.readouterr().out
    assert status in (0, 1), out
    assert "internal error" not in out and "Traceback" not in out, out
    if status == 1:
        fails = [line for line in out.splitlines() if line.startswith("FAIL")]
        assert len(fails) == 1, out
    return status, out


def _gives(out: str) -> tuple[int, set[str]]:
    """(lights, approximation kinds) of an ok `scenes check`."""
    lines = out.splitlines()
    (lights,) = [int(m.group(1)) for line in lines if (m := LIGHTS.match(line))]
    return lights, {m.group(1) for line in lines if (m := KIND.match(line))}


def _id(stage: str) -> str:
    """arnold-usd:test_0181/test.usda, openusd:testUsdImagingGLFraming/framing.usda, ..."""
    parts = stage.split("/")
    folder = parts[-3] if parts[-2] == "data" else parts[-2]
    return f"{parts[0]}:{folder}/{parts[-1]}"


@pytest.mark.parametrize("stage", sorted(STAGES), ids=_id)
def test_scenes_check_gives_what_the_table_pins(stage, tmp_path, capsys):
    path = CORPUS / stage
    expected = STAGES[stage]
    status, out = _check(path, capsys)
    if expected[0] == "ok":
        assert status == 0, f"{stage}: now refused:\n{out}"
        assert _gives(out) == expected[1:], f"{stage}: gives (lights, kinds) {_gives(out)}, pinned {expected[1:]}"
        if expected[2]:  # --strict refuses the first approximation by the prim's name
            status, out = _check(path, capsys, "--strict")
            assert status == 1 and "refused by --strict" in out, out
        return
    assert status == 1, f"{stage}: now loads, pinned {expected[0]}:\n{out}"
    fail = next(line for line in out.splitlines() if line.startswith("FAIL"))
    if expected[0] == "refused":
        assert expected[1] in fail, f"{stage}: {fail}"
        return
    assert SHOT_HINT in fail, f"{stage}: {fail}"
    shot = tmp_path / "shot.usda"
    assert run_command("scenes", "shot", path, "--out", shot) == 0, capsys.readouterr()
    capsys.readouterr()
    status, out = _check(shot, capsys)
    assert status == 0, f"{stage}: its shot is refused:\n{out}"
    assert _gives(out) == expected[1:], f"{stage}: its shot gives {_gives(out)}, pinned {expected[1:]}"


def _git_blob(data: bytes) -> str:
    """The file's git blob id (`git hash-object`), which SOURCES.md gives as the source has it."""
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def _listed() -> dict[str, str]:
    """SOURCES.md's files table: path under tests/corpus -> git blob id."""
    rows = re.findall(
        r"^\| `([^`]+)` \| [^|]+ \| `[^`]+` \| `([0-9a-f]{40})` \|$", (CORPUS / "SOURCES.md").read_text(), re.M
    )
    return dict(rows)


def test_every_corpus_file_is_listed_with_its_source_and_unchanged():
    files = {p.relative_to(CORPUS).as_posix() for p in CORPUS.rglob("*") if p.is_file() and p.name != "SOURCES.md"}
    listed = _listed()
    assert files == set(listed), f"not in SOURCES.md: {files - set(listed)}; listed, absent: {set(listed) - files}"
    changed = [f for f in sorted(files) if _git_blob((CORPUS / f).read_bytes()) != listed[f]]
    assert not changed, f"edited since copied (the corpus is the sources' files as published): {changed}"
    sizes = {f: (CORPUS / f).stat().st_size for f in files}
    assert max(sizes.values()) < 1_000_000 and sum(sizes.values()) < 2_000_000, sizes


def test_every_stage_file_is_pinned_or_composed_by_one():
    """A layer dropped into the corpus without its row in STAGES would go unchecked."""
    composed = set()
    for name in STAGES:
        stage = Usd.Stage.Open(str(CORPUS / name))  # held: its layers live as long as it does
        composed |= {Path(layer.realPath).resolve() for layer in stage.GetUsedLayers() if layer.realPath}
    for path in CORPUS.rglob("*.usd*"):
        name = path.relative_to(CORPUS).as_posix()
        assert name in STAGES or path.resolve() in composed, f"{name}: neither pinned in STAGES nor composed by a stage"
