"""UsdLux's formulas (OpenUSD's lightAPI.h / schema.usda and the UsdLux clarification) held to
closed forms by rendering: a Lambertian floor (albedo 0.18, y = 0) seen from straight above,
lit by one light, on every backend."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, UsdLux
from render_helpers import render_stage
from usd_builders import floor_from_above, save

from pipeline.camera_rays import primary_ray
from pipeline.usd.loader import load_scene

ALBEDO = 0.18
RES = (16, 12)
BACKENDS = ["embree", "vulkan", "mitsuba"]


def floor_stage(tmp_path):
    return floor_from_above(tmp_path / "s.usda", RES)


def floor_pixels(scene) -> np.ndarray:
    """(H, W) bool: the pixels whose primary ray hits the 2 x 2 floor."""
    on = np.zeros((RES[1], RES[0]), bool)
    for py in range(RES[1]):
        for px in range(RES[0]):
            o, d = primary_ray(scene, 0, px, py)
            x = o + (-o[1] / d[1]) * d
            on[py, px] = abs(x[0]) < 0.99 and abs(x[2]) < 0.99
    return on


def render(backend, path, out, method, spp=64):
    return render_stage(backend, path, out, method, spp=spp)[-1]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("angle", [60.0, 90.0])
def test_normalized_distant_light_lights_a_facing_plane_with_irradiance_intensity(tmp_path, backend, angle):
    """Normalized, the irradiance at normal incidence is `intensity` at any angle (the schema's
    size factor pi sin^2(angle / 2)): the floor shows albedo / pi * intensity. restir's one
    unshadowed candidate a pixel is an unbiased estimate; the tolerance is 5 standard errors of
    the floor's mean from the pixels' own spread."""
    st = floor_stage(tmp_path)
    sun = UsdLux.DistantLight.Define(st, "/World/Sun")
    sun.AddRotateXOp().Set(-90.0)  # -Z onto -Y: straight down
    sun.GetAngleAttr().Set(angle)
    sun.GetIntensityAttr().Set(5.0)
    sun.GetNormalizeAttr().Set(True)
    path = save(st)
    img = render(backend, path, tmp_path / backend, "restir")
    lum = img.rgb.astype(np.float64)[..., 1][floor_pixels(load_scene(path))]
    expected = ALBEDO / np.pi * 5.0
    se = lum.std(ddof=1) / np.sqrt(lum.size)
    assert abs(lum.mean() - expected) < 5 * se + 1e-4 * expected, (lum.mean(), expected, se)


@pytest.mark.parametrize("backend", BACKENDS)
def test_normalized_radius_zero_sphere_light_is_the_small_sphere_limit(tmp_path, backend):
    """A normalized SphereLight of radius 0 has radiant intensity intensity / 4 (the limit of a
    normalized sphere as its radius goes to 0): the floor shows albedo / pi * I cos / d^2 at each
    pixel, with no noise (a point light)."""
    st = floor_stage(tmp_path)
    bulb = UsdLux.SphereLight.Define(st, "/World/Bulb")
    bulb.CreateRadiusAttr(0.0)
    bulb.CreateIntensityAttr(8.0)
    bulb.GetNormalizeAttr().Set(True)
    bulb.AddTranslateOp().Set(Gf.Vec3d(0.2, 1.0, -0.1))
    path = save(st)
    scene = load_scene(path)
    got = render(backend, path, tmp_path / backend, "reference", spp=4).rgb.astype(np.float64)
    want = np.zeros_like(got)
    light = np.array([0.2, 1.0, -0.1])
    for py in range(RES[1]):
        for px in range(RES[0]):
            o, d = primary_ray(scene, 0, px, py)
            x = o + (-o[1] / d[1]) * d
            if abs(x[0]) > 1 or abs(x[2]) > 1:
                continue
            w = light - x
            dist = np.linalg.norm(w)
            want[py, px] = ALBEDO / np.pi * (8.0 / 4.0) * (w[1] / dist) / dist**2
    assert (want > 0).mean() > 0.5
    np.testing.assert_allclose(got, want, rtol=2e-3, atol=1e-6)
