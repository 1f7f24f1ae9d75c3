"""The `vulkan` backend: renderers/vulkan, a C++17 host on Vulkan 1.2 compute with GLSL passes;
rays go through VK_KHR_ray_query where the device offers it, else through a host-built BVH
traversed in the shaders (any Vulkan device; lavapipe in CI)."""

from __future__ import annotations

import functools
import os
import subprocess

from core.provenance import ROOT

from ..base import SCENE_FEATURES, Job
from ..native import NativeBinaryRenderer

# The set-up's second lavapipe (Mesa 25 from bookworm-backports, unpacked, not installed): it
# offers VK_KHR_ray_query, which Debian 12's Mesa 22.3 lacks. Use it with
# VK_ICD_FILENAMES=<this> (alone) or VK_ADD_DRIVER_FILES=<this> (beside the system's drivers).
RAY_QUERY_LAVAPIPE_ICD = ROOT / "build" / "lavapipe-ray-query" / "lvp_icd.json"

# Scene features (core.features) the binary renders; "vpl": instant radiosity, light
# paths traced by shaders/vpl.comp, the VPL set appended and the alias table rebuilt on the host.
FEATURES = SCENE_FEATURES


class VulkanRenderer(NativeBinaryRenderer):
    name = "vulkan"
    binary_name = "visreuse-vulkan"
    build_folder = "vulkan"
    env_override = "VISREUSE_VULKAN_BIN"
    features = FEATURES
    instancing = "copies"  # both traversals (bvh-compute, ray-query) expand instance tables on load
    # Its device and pipelines (~0.2-0.45 s a method's on lavapipe, even from Mesa's shader cache)
    # serve every job list a batch worker gives it (renderers/native.py).
    serves_lists = True

    def _instancing_notes(self, header: dict, record: dict) -> list[dict]:
        from core.instances import copies_note, header_tables

        traversal = record.get("traversal", "")
        what = {
            "bvh-compute": "the host BVH holds a copy of every instance's triangles (the same image)",
            "ray-query": "a bottom level per prototype, a top-level instance per copy; the shaders' world-space "
            "triangle array holds every copy (the same image)",
        }.get(traversal)
        note = copies_note(f"vulkan {traversal}".strip(), header_tables(header), what)
        return [note] if note else []

    device_env = "VISREUSE_VULKAN_DEVICE"  # optional: --device INDEX|NAME-substring
    validate_env = "VISREUSE_VULKAN_VALIDATE"  # "1": run with the Khronos validation layer
    traversal_env = "VISREUSE_VULKAN_TRAVERSAL"  # optional: auto (default), bvh-compute, ray-query

    def selection_arguments(self) -> list[str]:
        """--device / --traversal from the environment: which device, and how rays are traced."""
        args = []
        if os.environ.get(self.device_env):
            args += ["--device", os.environ[self.device_env]]
        if os.environ.get(self.traversal_env):
            args += ["--traversal", os.environ[self.traversal_env]]
        return args

    @functools.lru_cache(maxsize=8)  # noqa: B019 (renderers are the registry's process-wide instances)
    def _selected(self, selection: tuple[str, ...]) -> tuple[str, str]:
        """(device; driver; traversal) a render would use, or why it can't render."""
        exe = self.binary()
        try:
            p = subprocess.run([str(exe), "--selected", *selection], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError) as e:
            return "", f"binary {exe} --selected does not run: {e}"
        if p.returncode != 0 or not p.stdout.strip():
            return "", (p.stderr or p.stdout).strip() or f"{exe} --selected: exit code {p.returncode}"
        return p.stdout.strip(), ""

    def version(self) -> str:
        """The binary's version and the device, driver and traversal it renders with: a job
        rendered on another device or driver is another job (batch cache keys hold this)."""
        base = super().version()
        selected, _ = self._selected(tuple(self.selection_arguments()))
        return f"{base}; {selected}" if selected else base

    @functools.lru_cache(maxsize=8)  # noqa: B019 (renderers are the registry's process-wide instances)
    def devices(self) -> tuple[tuple[str, ...], str]:
        """(lines of `--list-devices`, why there are none)."""
        exe = self.binary()
        try:
            p = subprocess.run([str(exe), "--list-devices"], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.SubprocessError) as e:
            return (), f"binary {exe} --list-devices does not run: {e}"
        lines = tuple(line for line in p.stdout.splitlines() if line.strip())
        if p.returncode != 0 or not lines:
            why = (p.stderr or p.stdout).strip() or f"exit code {p.returncode}"
            return (), f"no Vulkan device: {exe} --list-devices: {why}"
        return lines, ""

    def availability(self) -> tuple[bool, str]:
        ok, why = super().availability()
        if not ok:
            return ok, why
        lines, why = self.devices()
        if not lines:
            return False, why
        selected, why = self._selected(tuple(self.selection_arguments()))
        return (bool(selected), why)

    def extra_arguments(self, job: Job) -> list[str]:
        args = self.selection_arguments()
        if os.environ.get(self.validate_env, "") not in ("", "0"):
            args.append("--validate")
        return args
