"""The reference's share of the lights Mitsuba has no exact emitter for (UsdLux.ShapingAPI spots:
Mitsuba's `spot` ramps linearly between two angles and has no focus or tint). Their direct light
is estimated here with this backend's own sampling path instead of Mitsuba's integrator: the
passes' G-buffer hit at each pixel centre, emitter records of those lights only (pipeline/
emitters.py, the spec's source pdf), f / pdf times Mitsuba's own shadow-ray visibility, `spp`
independent samples a pixel. Unbiased, and the same integrand as the methods; what it does not
give is an independent implementation of the shaping (the shared vectors and the closed-form
test against the schema's formula cover that). renderers/mitsuba/README.md says so."""

from __future__ import annotations

import numpy as np

from core.emitters import emitter_records
from core.ir import Scene

from .emitters import EmitterTable, scene_link_masks, scene_textures
from .env import load
from .rng import Rng

mi, dr, _variant, _ = load()


def shaped_lights(scene: Scene) -> list[int]:
    return [j for j, light in enumerate(scene.lights) if light.shaping is not None]


def own_sampling_reference(
    scene: Scene, frame: int, lights: list[int], spp: int, seed: int, image_frame: int, geometry
) -> tuple[np.ndarray, np.ndarray, int]:
    """(mean (N, 3), variance of the mean (N, 3), shadow rays) of `lights`' direct light."""
    from .passes import Frame, Tracer, gbuffer

    W, H = scene.resolution
    N = W * H
    records = emitter_records(scene, frame)
    records = records[np.isin(records[:, 19].astype(np.int64), lights)]
    E = EmitterTable(records, textures=scene_textures(scene), link_masks=scene_link_masks(scene))
    fr = Frame(scene, frame, geometry)
    S = gbuffer(scene, fr)
    rng = Rng(seed, image_frame, dr.arange(mi.UInt32, N), "reference")
    tracer = Tracer()
    s1, s2 = np.zeros((N, 3)), np.zeros((N, 3))
    for _ in range(spp):
        u0, u1, u2 = rng.next(), rng.next(), rng.next()
        e, u, v = E.sample_at(S.position, u0, u1, u2)
        pdf = E.source_pdf_at(S.position, e, u, v)
        c = E.evaluate(S, e, u, v)
        active = S.valid & (c.p_hat > 0) & (pdf > 0)
        seen = tracer.visible(fr.geometry, S.position, S.normal, c.to_light, c.distance, active)
        k = dr.select(active & seen, 1.0 / dr.select(pdf > 0, pdf, 1.0), 0.0)
        x = np.stack([(c.f.x * k).numpy(), (c.f.y * k).numpy(), (c.f.z * k).numpy()], -1).astype(np.float64)
        s1 += x
        s2 += x * x
    mean = s1 / spp
    var = np.maximum(s2 / spp - mean * mean, 0.0) / (spp - 1) if spp > 1 else np.zeros_like(mean)
    return mean, var, tracer.rays
