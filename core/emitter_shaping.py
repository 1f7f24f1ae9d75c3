"""UsdLux.ShapingAPI as one factor on a light's emission: the numpy definition every backend's
shaping function (C++ native_common/emitters.cpp, GLSL emitters.glsl, Dr.Jit mitsuba/emitters.py)
is checked against through tests/vectors/emitters.json (its shaping cases).

The schema's words (docs/conventions.md "Lights" quotes them): with theta the angle between the
light's primary axis (local -Z) and the emission direction,
    cone  = 0 if theta > cutoff, else 1 - smoothstep(theta, smooth_start, cutoff),
            cutoff = radians(coneAngle), smooth_start = cutoff * (1 - softness)
    focus = lerp(|cos theta|^focus, focusTint, 1) = tint + (1 - tint) |cos theta|^focus
    factor (RGB) = cone * focus
"""

from __future__ import annotations

import numpy as np

from .rec709 import luminance


def shaping_fields(shaping, m: np.ndarray) -> np.ndarray:
    """The record's fields 20..29 for an ir.Shaping on a light with local->world `m`."""
    axis = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
    axis = axis / np.linalg.norm(axis)
    cutoff = np.radians(shaping.cone_angle_deg)
    out = np.zeros(10)
    out[0:3] = axis
    out[3] = cutoff
    out[4] = cutoff * (1.0 - shaping.cone_softness)
    out[5] = shaping.focus
    out[6:9] = shaping.focus_tint
    out[9] = 1.0
    return out


def smoothstep(x, e0, e1):
    t = np.clip((x - e0) / np.where(e1 > e0, e1 - e0, 1.0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def shaping_factor(record: np.ndarray, emit_dir: np.ndarray) -> np.ndarray:
    """(N, 3) RGB factor for unit emission directions (N, 3) (from the light towards the
    receiver) of one emitter record; ones where the record is not shaped."""
    emit_dir = np.atleast_2d(np.asarray(emit_dir, dtype=np.float64))
    if record[29] == 0:
        return np.ones((len(emit_dir), 3))
    axis, cutoff, start, focus, tint = record[20:23], record[23], record[24], record[25], record[26:29]
    cos_t = np.clip(emit_dir @ axis, -1.0, 1.0)
    theta = np.arccos(cos_t)
    soft = np.where(start < cutoff, 1.0 - smoothstep(theta, start, cutoff), 1.0)
    cone = np.where(theta > cutoff, 0.0, soft)
    falloff = np.abs(cos_t) ** focus if focus > 0 else np.ones_like(cos_t)
    return cone[:, None] * (tint + (1.0 - tint) * falloff[:, None])


def shaped_flux_fraction(record: np.ndarray, one_sided: bool, steps: int = 4096) -> float:
    """The share of the unshaped light's luminous flux that shaping lets out (the alias-table
    weight). Shaping is symmetric about the axis, so a 1D midpoint rule over theta suffices:
    one-sided rect/disk emit Lambertian about the axis (weight cos theta sin theta over the
    hemisphere), spheres and points isotropically (sin theta over the sphere)."""
    top = np.pi / 2 if one_sided else np.pi
    theta = (np.arange(steps) + 0.5) * (top / steps)
    axis = record[20:23]
    # any unit vector perpendicular to the axis gives the same factor (axial symmetry)
    perp = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    perp /= np.linalg.norm(perp)
    dirs = np.cos(theta)[:, None] * axis + np.sin(theta)[:, None] * perp
    lum = luminance(shaping_factor(record, dirs))
    weight = np.sin(theta) * (np.cos(theta) if one_sided else 1.0)
    return float(np.sum(lum * weight) / np.sum(weight))
