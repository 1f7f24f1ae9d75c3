"""The plan controls what runs: a scene that declares its metrics gets only those (no FLIP, no
rays/pixel where it did not ask), and the cross-reference backend is the spec's setting."""

from __future__ import annotations

from pxr import Usd, Vt

from pipeline.batch import spec as spec_mod
from pipeline.batch.run import run_batch
from pipeline.scenes_index import resolve
from pipeline.store import Store

SPEC = """
scenes = ["{scene}"]
backends = ["embree", "vulkan"]
methods = ["restir"]
seeds = [0]
frames = 2
resolution = [16, 12]
cross_reference = "vulkan"
[reference]
spp = 8
"""


def _declaring(tmp_path, metrics: list[str]) -> str:
    stage = Usd.Stage.Open(str(resolve("cornell")))
    layer = stage.GetRootLayer()
    data = dict(layer.customLayerData)
    data["visreuse"] = {**dict(data.get("visreuse", {})), "metrics": Vt.StringArray(metrics)}
    layer.customLayerData = data
    path = tmp_path / "declared.usda"
    layer.Export(str(path))
    return str(path)


def test_declared_metrics_gate_scoring_and_the_spec_names_the_cross_reference(tmp_path):
    scene = _declaring(tmp_path, ["rmspe", "time"])
    spec = spec_mod.loads(SPEC.format(scene=scene))
    assert spec.cross_reference == "vulkan"
    summary = run_batch(spec, tmp_path / "s.sqlite", tmp_path / "out", progress=False)
    assert summary.counts["ok"] == 4, summary
    with Store(tmp_path / "s.sqlite") as st:
        wide = st.metrics_wide(summary.run_id)
    methods = wide[wide.method == "restir"].set_index("backend")
    assert methods.rmspe.notna().all() and methods.ms_frame.notna().all()
    for undeclared in ("flip", "rays_per_pixel", "bv.bias"):
        assert undeclared not in wide.columns, undeclared
    # cross_reference = vulkan: embree's images are held to vulkan's reference, not the reverse
    assert methods.loc["embree", "xref.rmspe"] >= 0
    assert "xref.rmspe" not in methods.columns or methods["xref.rmspe"].isna().get("vulkan", True)


def test_cross_reference_must_name_a_backend():
    import pytest

    with pytest.raises(spec_mod.SpecError, match="cross_reference"):
        spec_mod.loads('cross_reference = ""')


def test_flip_is_scored_on_one_seed_a_group_on_the_cross_reference(tmp_path):
    """HDR-FLIP costs ~1500x RMSPE: the batch scores it on each (scene, backend, method, params)
    group's lowest seed, on the cross-reference backend only (run.flip_jobs); every job keeps
    its RMSPE."""
    spec = spec_mod.loads(SPEC.replace("seeds = [0]", "seeds = [3, 1]").format(scene=resolve("cornell")))
    summary = run_batch(spec, tmp_path / "s.sqlite", tmp_path / "out", progress=False)
    assert summary.counts["ok"] == 6, summary
    with Store(tmp_path / "s.sqlite") as st:
        wide = st.metrics_wide(summary.run_id)
    methods = wide[wide.method == "restir"]
    assert methods.rmspe.notna().all()
    flipped = methods[methods.flip.notna()]
    assert list(zip(flipped.backend, flipped.seed)) == [("vulkan", 1)]


def test_methods_by_scene_and_flip_off(tmp_path):
    """[methods_by_scene] gives a scene its own methods (the others keep `methods`), and
    `flip = false` scores no HDR-FLIP at all (~50 s a 1920x1080 image: the talk-scale spec);
    a method or scene it does not know is a named spec error."""
    text = (
        SPEC.replace('backends = ["embree", "vulkan"]', 'backends = ["embree"]')
        .replace('cross_reference = "vulkan"', "flip = false")
        .replace('scenes = ["{scene}"]', 'scenes = ["{scene}", "hard_cases"]')
        + '[methods_by_scene]\ncornell = ["wyman2021"]\n'
    )
    spec = spec_mod.loads(text.format(scene="cornell"))
    assert spec.flip is False and spec.methods_by_scene == {"cornell": ["wyman2021"]}
    summary = run_batch(spec, tmp_path / "s.sqlite", tmp_path / "out", progress=False)
    assert summary.counts["ok"] == 4, summary
    with Store(tmp_path / "s.sqlite") as st:
        wide = st.metrics_wide(summary.run_id)
    ran = sorted(zip(wide.scene, wide.method))
    assert ran == [
        ("cornell", "reference"),
        ("cornell", "wyman2021"),
        ("hard_cases", "reference"),
        ("hard_cases", "restir"),
    ]
    assert "flip" not in wide.columns and wide[wide.method != "reference"].rmspe.notna().all()
    assert spec_mod.loads("").flip is True
    import pytest

    for bad, named in (
        ('flip = "no"', "flip"),
        ('scenes = ["cornell"]\n[methods_by_scene]\ncornell = ["nope"]', "methods_by_scene: unknown methods"),
        ('scenes = ["cornell"]\n[methods_by_scene]\nvpl_room = ["restir"]', "vpl_room"),
    ):
        with pytest.raises(spec_mod.SpecError, match=named):
            spec_mod.loads(bad)
