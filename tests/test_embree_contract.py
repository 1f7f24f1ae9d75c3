"""The command-line contract of `visreuse render --backend embree` that later tooling relies on,
determinism, and the native reader's refusal of a bad interchange."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest
from render_helpers import CONTRACT_JOB, embree, flags, render

from core import interchange
from core.exr import read_exr
from pipeline.cli import main
from pipeline.scenes_index import resolve
from pipeline.usd.loader import load_scene


def test_render_writes_frames_and_record(tmp_path, capsys):
    out = tmp_path / "o"
    code = main(["render", "moving_occluder", *flags(backend="embree", out=out, **CONTRACT_JOB)])
    assert code == 0, capsys.readouterr().err
    record = json.loads((out / "render.json").read_text())
    assert record["frame_files"] == ["frame_0000.exr", "frame_0001.exr", "frame_0002.exr"]
    assert record["backend"] == "embree" and record["method"] == "tokuyoshi2024" and record["seed"] == 4
    assert record["params"]["m_init"] == 4 and record["params"]["spatial_k"] == 2
    assert record["resolution"] == [64, 48] and record["git_revision"]
    for t in record["timings"]:
        assert {"gbuffer", "initial", "temporal", "spatial", "shade", "total"} <= set(t["ms"])
        assert set(t["rays"]) == {"initial", "spatial", "final"}
    frame = read_exr(out / "frame_0002.exr")
    assert frame.rgb.shape == (48, 64, 3)
    assert frame.attributes["method"] == "tokuyoshi2024"
    assert frame.attributes["frame"] in ("2", 2)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--set", "m_init=0"], "m_init"),
        (["--set", "spatial_radius=0"], "spatial_radius"),
        (["--set", "bogus=1"], "bogus"),
        (["--set", "mis=heuristic"], "mis"),
        (["--spp", "-3"], "spp"),
        (["--resolution", "0x10"], "resolution"),
    ],
)
def test_impossible_parameters_are_named(tmp_path, capsys, argv, message):
    code = main(["render", "cornell", "--method", "restir", "--out", str(tmp_path / "o")] + argv)
    assert code == 2  # bad input: the README's exit code for usage errors
    assert message in capsys.readouterr().err


def test_unknown_scene_method_and_backend_are_named(tmp_path, capsys):
    assert main(["render", "cornell", "--method", "restir2", "--out", str(tmp_path)]) == 2
    assert "restir2" in capsys.readouterr().err
    assert main(["render", "cornell", "--backend", "optix", "--method", "restir", "--out", str(tmp_path)]) == 2
    assert "optix" in capsys.readouterr().err
    assert main(["render", "no_such_scene", "--method", "restir", "--out", str(tmp_path)]) == 2
    assert "no_such_scene" in capsys.readouterr().err


def test_missing_binary_is_a_clear_error(tmp_path, monkeypatch, capsys):
    from renderers.embree.plugin import EmbreeRenderer

    monkeypatch.setenv("VISREUSE_EMBREE_BIN", str(tmp_path / "no-such-binary"))
    r = EmbreeRenderer()
    ok, why = r.availability()
    assert not ok and "no-such-binary" in why
    assert main(["render", "cornell", "--method", "restir", "--out", str(tmp_path / "o")]) == 1
    assert "no-such-binary" in capsys.readouterr().err


def test_the_binary_itself_rejects_bad_parameters(tmp_path):
    folder = tmp_path / "scene"
    interchange.write(load_scene(resolve("cornell")), folder)
    exe = str(embree().binary())
    p = subprocess.run(
        [exe, "--scene", str(folder), "--method", "restir", "--out", str(tmp_path), "--set", "max_age=-1"],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and "max_age" in p.stderr
    p = subprocess.run(
        [exe, "--scene", str(folder), "--method", "nope", "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert p.returncode == 2 and "nope" in p.stderr


@pytest.mark.parametrize(
    "damage, message",
    [
        ("version", "version"),
        ("truncate", "truncated"),
        ("format", "format"),
        ("json", "JSON"),
    ],
)
def test_the_binary_refuses_a_bad_interchange(tmp_path, damage, message):
    folder = tmp_path / "scene"
    interchange.write(load_scene(resolve("cornell")), folder)
    header = json.loads((folder / "scene.json").read_text())
    if damage == "version":
        header["version"] = 99
    elif damage == "format":
        header["format"] = "something-else"
    if damage in ("version", "format"):
        (folder / "scene.json").write_text(json.dumps(header))
    elif damage == "truncate":
        blob = (folder / "scene.bin").read_bytes()
        (folder / "scene.bin").write_bytes(blob[: len(blob) // 2])
    elif damage == "json":
        (folder / "scene.json").write_text("{ not json")
    p = subprocess.run(
        [str(embree().binary()), "--scene", str(folder), "--method", "restir", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 3, p.stderr
    assert message in p.stderr


def test_same_seed_same_image_whatever_the_thread_count(tmp_path):
    folder = tmp_path / "scene"
    interchange.write(load_scene(resolve("petit_coin"), resolution=(96, 64)), folder)
    images = []
    for threads in (1, 2, 2):
        out = tmp_path / f"t{threads}-{len(images)}"
        out.mkdir()
        subprocess.run(
            [
                str(embree().binary()),
                "--scene",
                str(folder),
                "--method",
                "tokuyoshi2024",
                "--out",
                str(out),
                "--frames",
                "3",
                "--seed",
                "9",
                "--threads",
                str(threads),
            ],
            check=True,
        )
        images.append(read_exr(out / "frame_0002.exr").rgb)
    assert np.array_equal(images[0], images[1]) and np.array_equal(images[1], images[2])


def test_different_seeds_give_different_images(tmp_path):
    a = render(tmp_path / "a", "cornell", "restir", seed=1).frames[0]
    b = render(tmp_path / "b", "cornell", "restir", seed=2).frames[0]
    assert not np.array_equal(read_exr(a).rgb, read_exr(b).rgb)


def test_render_raw_ray_baseline_times_every_frame(tmp_path, capsys):
    """`visreuse render --raw-ray-baseline`: each frame's timings carry the bare-ray ms of its
    own shadow-ray count, and the summary line reads the frame as a multiple of it."""
    out = tmp_path / "o"
    code = main(
        [
            "render",
            "petit_coin",
            "--method",
            "tokuyoshi2024",
            "--out",
            str(out),
            "--frames",
            "2",
            "--resolution",
            "32x18",
            "--raw-ray-baseline",
        ]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    timings = json.loads((out / "render.json").read_text())["timings"]
    assert len(timings) == 2
    for t in timings:
        assert t["shadow_rays"] > 0 and t["raw_ray_ms"] > 0
    assert "the same rays bare" in captured.out
    plain = tmp_path / "plain"
    assert (
        main(
            [
                "render",
                "petit_coin",
                "--method",
                "tokuyoshi2024",
                "--out",
                str(plain),
                "--frames",
                "1",
                "--resolution",
                "32x18",
            ]
        )
        == 0
    )
    assert all("raw_ray_ms" not in t for t in json.loads((plain / "render.json").read_text())["timings"])
