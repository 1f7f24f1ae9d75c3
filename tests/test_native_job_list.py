"""The native binaries' job list (`--scene DIR --jobs FILE`) as NativeBinaryRenderer.render_many
drives it, on the real Embree binary: one process renders many jobs of a scene from the job's
interchange folder, without the USD layer; a bad job fails alone; a job that crashes the binary
fails alone and the jobs after it are rendered by a fresh process."""

import json
import stat
import subprocess
import sys
from pathlib import Path

from render_helpers import embree

_CHECK = """
import json, sys
sys.path.insert(0, {root!r})
from pathlib import Path
from renderers.base import Job
from renderers.embree.plugin import EmbreeRenderer
jobs = [Job(scene="cornell.usda", backend="embree", method=m, out=str(Path({tmp!r}) / f"{{i}}-{{m}}"), seed=i,
            frames=2, params=p, interchange={scene!r})
        for i, (m, p) in enumerate([("restir", {{}}), ("restir", {{"m_init": 0}}), ("tokuyoshi2024", {{}}),
                                     ("bitterli2020", {{}})])]
results = [(job.seed, job.method, type(r).__name__, str(r) if isinstance(r, Exception) else r.record["seed"])
           for job, r in EmbreeRenderer().render_many(jobs)]
print(json.dumps({{"results": results, "usd_loaded": any(m.startswith("pxr") for m in sys.modules)}}))
"""

# Crashes (SIGSEGV) on the method named, after the real binary's "started" line, as a native
# crash in the middle of a job list would.
_CRASHING = """#!{python}
import json, os, signal, subprocess, sys, tempfile
args = sys.argv[1:]
if "--jobs" not in args:
    os.execv({real!r}, [{real!r}, *args])
at = args.index("--jobs")
for job in json.load(open(args[at + 1])):
    if job["method"] == "tokuyoshi2024":
        print("visreuse-job " + json.dumps({{"id": job["id"], "status": "started"}}), flush=True)
        os.kill(os.getpid(), signal.SIGSEGV)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as one:
        json.dump([job], one)
    subprocess.run([{real!r}, *args[:at], "--jobs", one.name])
"""


def _scene(tmp_path) -> str:
    from core import interchange
    from pipeline.usd.loader import load_scene

    folder = tmp_path / "scene"
    interchange.write(load_scene("scenes/usd/cornell.usda", resolution=(24, 16)), folder)
    return str(folder)


def _render_many(tmp_path, env=None) -> dict:
    code = _CHECK.format(
        root=str(Path(__file__).resolve().parent.parent), tmp=str(tmp_path / "out"), scene=_scene(tmp_path)
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_one_process_many_jobs_without_usd(tmp_path):
    embree()
    got = _render_many(tmp_path)
    assert not got["usd_loaded"]  # the job's interchange, not the stage
    results = {seed: (kind, why) for seed, _, kind, why in got["results"]}
    assert sorted(results) == [0, 1, 2, 3]
    assert results[1][0] == "ParameterError" and "m_init" in results[1][1]  # the bad job's own reason
    assert {s: r for s, r in results.items() if s != 1} == {
        0: ("RenderResult", 0),
        2: ("RenderResult", 2),
        3: ("RenderResult", 3),
    }
    assert len(list((tmp_path / "out").glob("*/frame_0001.exr"))) == 3


def test_a_crash_fails_its_job_and_the_rest_still_render(tmp_path, monkeypatch):
    import os

    crashing = tmp_path / "visreuse-embree-crashing"
    crashing.write_text(_CRASHING.format(python=sys.executable, real=str(embree().built_binary())))
    crashing.chmod(crashing.stat().st_mode | stat.S_IEXEC)
    results = _render_many(tmp_path, env={**os.environ, "VISREUSE_EMBREE_BIN": str(crashing)})["results"]
    kinds = {m: (kind, why) for _, m, kind, why in results if kind != "ParameterError"}
    assert kinds["tokuyoshi2024"][0] == "RenderError" and "signal 11" in kinds["tokuyoshi2024"][1]
    assert kinds["bitterli2020"][0] == "RenderResult"  # after the crash, in a fresh process
    assert kinds["restir"][0] == "RenderResult"


_ENSURE = """
import sys
sys.path.insert(0, {root!r})
from pipeline.batch import interchanges
print(interchanges.ensure({out!r}, "scenes/usd/cornell.usda", (24, 16), "source-hash-of-cornell"))
print(any(m.startswith("pxr") for m in sys.modules))
"""


def test_interchange_is_written_once_per_results_folder(tmp_path):
    """Content-addressed by its scene hash, found again by the scene's source hash without
    parsing USD, and written again when damaged."""
    from core import interchange

    def ensure() -> tuple[Path, bool]:
        code = _ENSURE.format(root=str(Path(__file__).resolve().parent.parent), out=str(tmp_path / "scenes"))
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        folder, usd = p.stdout.split()
        return Path(folder), usd == "True"

    folder, usd = ensure()
    assert usd and folder.name == interchange.read_header(folder)["scene_hash"]
    assert interchange.read(folder).resolution == (24, 16)
    again, usd = ensure()
    assert again == folder and not usd  # reused: the stage was not parsed again
    blob = folder / "scene.bin"
    blob.write_bytes(blob.read_bytes()[:100])  # damaged: written again, whole
    again, usd = ensure()
    assert again == folder and usd and interchange.read(folder).resolution == (24, 16)
    assert [p.name for p in (tmp_path / "scenes").iterdir() if p.name.startswith(".")] == []


def test_a_job_without_an_interchange_fails_alone_naming_itself_once(tmp_path):
    """A job the pipeline did not attach an interchange to is refused by name (once, not with the
    backend's prefix twice) and the jobs beside it still render."""
    from renderers.base import Job
    from renderers.embree.plugin import EmbreeRenderer

    embree()
    scene = _scene(tmp_path)
    common = dict(scene="cornell.usda", backend="embree", frames=1, resolution=(16, 9))
    jobs = [
        Job(method="restir", out=str(tmp_path / "bare"), **common),
        Job(method="restir", out=str(tmp_path / "ok"), interchange=str(scene), **common),
    ]
    results = {job.out: r for job, r in EmbreeRenderer().render_many(jobs)}
    bare = str(results[str(tmp_path / "bare")])
    assert "carries no scene interchange" in bare and bare.count("embree restir on cornell.usda") == 1
    assert not isinstance(results[str(tmp_path / "ok")], Exception)
