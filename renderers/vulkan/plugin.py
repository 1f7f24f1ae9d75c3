"""The `vulkan` backend: renderers/vulkan, a C++17 host on Vulkan 1.2 compute with GLSL passes
and a host-built BVH traversed in the shaders (any Vulkan device; lavapipe in CI)."""
from __future__ import annotations

import functools
import os
import subprocess

from ..base import Job
from ..native import NativeBinaryRenderer

# Scene features (pipeline.plan.features) the binary renders; "vpl": instant radiosity, light
# paths traced by shaders/vpl.comp, the VPL set appended and the alias table rebuilt on the host.
FEATURES = frozenset({"rect", "disk", "sphere", "distant", "point", "emissive_mesh",
                      "animation", "camera_motion", "vpl"})


class VulkanRenderer(NativeBinaryRenderer):
    name = "vulkan"
    binary_name = "visreuse-vulkan"
    build_folder = "vulkan"
    env_override = "VISREUSE_VULKAN_BIN"
    features = FEATURES
    device_env = "VISREUSE_VULKAN_DEVICE"    # optional: --device INDEX|NAME-substring
    validate_env = "VISREUSE_VULKAN_VALIDATE"  # "1": run with the Khronos validation layer

    @functools.lru_cache(maxsize=1)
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
        return (bool(lines), why)

    def extra_arguments(self, job: Job) -> list[str]:
        args = []
        if os.environ.get(self.device_env):
            args += ["--device", os.environ[self.device_env]]
        if os.environ.get(self.validate_env, "") not in ("", "0"):
            args.append("--validate")
        return args
