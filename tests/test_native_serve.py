"""A backend that serves lists (renderers/native.py, `--serve` in job_cli.h; Vulkan) keeps its
binary between job lists: the second list of a worker reuses the process and the pipelines the
first made, and a kept binary that has died is replaced instead of failing the next list."""

from __future__ import annotations

import os
import signal

from render_helpers import require

from renderers.base import Job, RenderResult
from renderers.vulkan.plugin import VulkanRenderer

RES = (48, 27)


def _jobs(folder, tmp_path, tag: str, scene: str) -> list[Job]:
    return [
        Job(
            scene=scene,
            backend="vulkan",
            method=m,
            out=str(tmp_path / f"{tag}-{m}"),
            seed=1,
            frames=2,
            resolution=RES,
            interchange=str(folder),
        )
        for m in ("restir", "tokuyoshi2024")
    ]


def _rendered(renderer, jobs) -> list[RenderResult]:
    results = [r for _, r in renderer.render_many(jobs)]
    assert all(isinstance(r, RenderResult) for r in results), results
    return results


def test_the_next_list_reuses_the_binary_and_its_pipelines(interchange_folder, tmp_path):
    require("vulkan")
    renderer = VulkanRenderer()
    first = _rendered(renderer, _jobs(interchange_folder("cornell", RES), tmp_path, "a", "cornell"))
    server = renderer._server.process
    assert first[0].record["pipelines"]["made"] > 0
    # Another scene, as the next chunk of a batch worker: the same process, no pipeline made.
    second = _rendered(renderer, _jobs(interchange_folder("petit_coin", RES), tmp_path, "b", "petit_coin"))
    assert renderer._server.process is server and server.poll() is None
    assert [r.record["pipelines"]["made"] for r in second] == [0, 0]
    assert all(r.record["scene_hash"] != first[0].record["scene_hash"] for r in second)


def test_a_dead_kept_binary_is_replaced(interchange_folder, tmp_path):
    require("vulkan")
    renderer = VulkanRenderer()
    folder = interchange_folder("cornell", RES)
    _rendered(renderer, _jobs(folder, tmp_path, "a", "cornell"))
    dead = renderer._server.process
    os.kill(dead.pid, signal.SIGKILL)
    dead.wait()
    again = _rendered(renderer, _jobs(folder, tmp_path, "b", "cornell"))
    assert renderer._server.process is not dead
    assert again[0].record["pipelines"]["made"] > 0  # a fresh process made them again


def test_a_second_caller_at_once_gets_a_process_of_its_own(interchange_folder, tmp_path):
    """Two lists at the same time on one plugin (a Dask worker's threads share it): the one that
    finds the kept binary busy renders in a process of its own; both lists come out whole."""
    require("vulkan")
    renderer = VulkanRenderer()
    folder = interchange_folder("cornell", RES)
    first = renderer.render_many(_jobs(folder, tmp_path, "a", "cornell"))
    _, one = next(first)  # the kept binary now waits for our go-ahead in the middle of its list
    kept = renderer._server.process
    second = _rendered(renderer, _jobs(folder, tmp_path, "b", "cornell"))
    rest = [r for _, r in first]
    assert all(isinstance(r, RenderResult) for r in [one, *rest, *second])
    assert renderer._server.process is kept and kept.poll() is None
    assert second[0].record["pipelines"]["made"] > 0  # the other process made its own


def test_a_caller_that_stops_ends_the_binary_at_once(interchange_folder, tmp_path):
    """A caller that stops taking a list's results (closes the generator: an interrupted batch)
    ends its binary there and then, reaped with its pipes and stderr file closed, instead of
    leaving them to the garbage collector; the next list gets a fresh binary."""
    require("vulkan")
    renderer = VulkanRenderer()
    folder = interchange_folder("cornell", RES)
    results = renderer.render_many(_jobs(folder, tmp_path, "a", "cornell"))
    next(results)  # the kept binary now waits for our go-ahead in the middle of its list
    kept = renderer._server
    results.close()
    assert kept.process.returncode is not None  # waited for, not only told to stop
    assert kept.process.stdout.closed and kept.stderr.closed
    assert renderer._server is None
    again = _rendered(renderer, _jobs(folder, tmp_path, "b", "cornell"))
    assert renderer._server.process is not kept.process
    assert len(again) == 2
