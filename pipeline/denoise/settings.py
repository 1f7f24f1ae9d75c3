"""The spec's `[denoise]` table: whether method jobs' frames are denoised and scored again
(`enabled`, default false), which frames (`frames`: "last", the default, "steady" (every frame
but the first where there are more) or a list of frame indices, negative from the end) and on
which backends (`backends`: a list of names, default every backend)."""

from __future__ import annotations

from dataclasses import dataclass


class DenoiseSpecError(ValueError):
    pass


@dataclass(frozen=True)
class DenoiseSettings:
    enabled: bool = False
    frames: str | tuple[int, ...] = "last"
    backends: tuple[str, ...] | None = None  # None: every backend

    def applies(self, backend: str) -> bool:
        return self.enabled and (self.backends is None or backend in self.backends)

    def chosen(self, count: int) -> list[int]:
        """The indices, in order and without repeats, of the frames of a `count`-frame job to denoise."""
        if self.frames == "last":
            picked = [count - 1]
        elif self.frames == "steady":
            picked = list(range(1, count)) if count > 1 else [0]
        else:
            picked = [f if f >= 0 else count + f for f in self.frames if isinstance(f, int)]
        return sorted({f for f in picked if 0 <= f < count})

    def describe(self) -> str:
        frames = self.frames if isinstance(self.frames, str) else ", ".join(map(str, self.frames))
        on = ", ".join(self.backends) if self.backends is not None else "every backend"
        return f"frames {frames}, on {on}"


def parse(table, source: str) -> DenoiseSettings:
    if not isinstance(table, dict):
        raise DenoiseSpecError(f"{source}: denoise: expected a table ([denoise])")
    unknown = set(table) - {"enabled", "frames", "backends"}
    if unknown:
        raise DenoiseSpecError(f"{source}: denoise: unknown keys {', '.join(sorted(unknown))}")
    enabled = table.get("enabled", False)
    if not isinstance(enabled, bool):
        raise DenoiseSpecError(f"{source}: denoise.enabled must be true or false")
    frames = table.get("frames", "last")
    if isinstance(frames, list):
        if not frames or not all(isinstance(f, int) and not isinstance(f, bool) for f in frames):
            raise DenoiseSpecError(f'{source}: denoise.frames: expected "last", "steady" or a list of frame indices')
        frames = tuple(frames)
    elif frames not in ("last", "steady"):
        raise DenoiseSpecError(
            f'{source}: denoise.frames = {frames!r}: expected "last", "steady" or a list of frame indices'
        )
    backends = table.get("backends")
    if backends is not None:
        if not isinstance(backends, list) or not backends or not all(isinstance(b, str) for b in backends):
            raise DenoiseSpecError(f"{source}: denoise.backends: expected a list of backend names")
        backends = tuple(backends)
    return DenoiseSettings(enabled, frames, backends)
