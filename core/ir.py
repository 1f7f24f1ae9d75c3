"""The scene IR: what a USD stage means to visreuse, in plain dataclasses and numpy arrays.

Conventions (docs/conventions.md has the long form):
- World space is right-handed, +Y up, metres (the loader converts upAxis and metersPerUnit).
- Transforms are 4x4 float64 matrices in the column-vector convention: p_world = M @ [p, 1].
  (USD's Gf matrices are row-vector; the loader transposes them.) One matrix per frame.
- The camera looks along its local -Z with +X right and +Y up (USD's convention).
- Lights emit along their local -Z (UsdLux). Radiance is the UsdLux product
  intensity * 2^exposure * color (* blackbody RGB), divided by the area when `normalize` is on.
- Colours are linear Rec.709 RGB.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

LIGHT_TYPES = ("rect", "disk", "sphere", "distant", "point", "dome")


@dataclass
class Camera:
    path: str
    to_world: np.ndarray  # (F, 4, 4) camera -> world per frame
    tan_half_fov_y: float  # from verticalAperture / (2 * focalLength), at frame 0
    near: float
    far: float
    # Per frame (F, 3): tan_half_fov_y and the projection's shift (shift_x, shift_y) in units of
    # the half image (aperture offsets: 2 offset / aperture, after the conform), for a zoom or an
    # offset camera. None: (tan_half_fov_y, 0, 0) at every frame.
    lens: np.ndarray | None = None
    # UsdGeom.Camera projection "orthographic": parallel rays along local -Z from the points of the
    # view window (pipeline/camera_rays.py); tan_half_fov_y and lens[:, 0] then hold the window's
    # half height in camera units instead of a tangent.
    orthographic: bool = False

    def lens_at(self, frame: int) -> tuple[float, float, float]:
        if self.lens is None:
            return self.tan_half_fov_y, 0.0, 0.0
        t, sx, sy = (float(v) for v in self.lens[frame])
        return t, sx, sy


WRAP_MODES = ("repeat", "clamp", "mirror", "black")  # UsdUVTexture wrapS/wrapT (useMetadata -> repeat)


@dataclass
class Texture:
    """A decoded image a material reads through UVs, bilinearly filtered by every backend.

    The loader bakes what is per-texel arithmetic: sRGB -> linear (sourceColorSpace), then the
    UsdUVTexture's `scale` and `bias`, so backends only filter and wrap. Row 0 is the image's
    top row; UV (0, 0) is its bottom-left corner (USD's st convention: t points up).
    """

    path: str  # the asset path as resolved (for records and messages)
    pixels: np.ndarray  # (H, W, 3) float32, linear RGB, scale and bias applied
    wrap_s: str = "repeat"  # one of WRAP_MODES
    wrap_t: str = "repeat"


@dataclass
class Mesh:
    path: str
    positions: np.ndarray  # (N, 3) float32, local space (metres, Y-up applied in to_world)
    indices: np.ndarray  # (T, 3) uint32, fan-triangulated, winding as authored
    to_world: np.ndarray  # (F, 4, 4)
    albedo: np.ndarray  # (3,) diffuseColor, two-sided Lambertian
    emission: np.ndarray  # (3,) emissiveColor radiance; nonzero -> every triangle is a light
    left_handed: bool = False  # USD orientation == leftHanded flips the front face
    # Spatially varying albedo (None: the constant `albedo` above). The shading albedo is
    #   corner_albedo interpolated with the hit's barycentrics (or `albedo` when None)
    #   x texture(uv interpolated the same way) when albedo_texture is set.
    corner_albedo: np.ndarray | None = None  # (T, 3, 3) float32 linear RGB per triangle corner
    uvs: np.ndarray | None = None  # (T, 3, 2) float32 per triangle corner
    albedo_texture: int | None = None  # index into Scene.textures
    # A textured emitter: emitted radiance at a point = emission x texture(uv interpolated with
    # the point's barycentrics). None: the constant `emission`. Needs `uvs`.
    emission_texture: int | None = None  # index into Scene.textures
    # A deforming mesh (UsdSkel skinning and blend shapes, time-sampled points): its local-space
    # points at every frame (F, N, 3) float32, replacing `positions` at frame f (positions is
    # frame 0's). None for a mesh that moves only rigidly by to_world. Topology is fixed.
    points_per_frame: np.ndarray | None = None

    @property
    def deforming(self) -> bool:
        p = self.points_per_frame
        return p is not None and not np.array_equal(p, np.broadcast_to(p[:1], p.shape))

    @property
    def animated(self) -> bool:
        return self.deforming or not np.allclose(self.to_world, self.to_world[:1])

    def local_positions(self, frame: int) -> np.ndarray:
        """(N, 3) local-space points at `frame` (the frame's deformed points when it deforms)."""
        return self.positions if self.points_per_frame is None else self.points_per_frame[frame]

    def world_positions(self, frame: int) -> np.ndarray:
        """(N, 3) float64 world-space points at `frame`."""
        m = self.to_world[frame]
        return self.local_positions(frame).astype(np.float64) @ m[:3, :3].T + m[:3, 3]


@dataclass
class Instances:
    """One instance table of a PointInstancer: each row places a prototype mesh in the world.

    Row k renders Scene.prototypes[prototype[k]] moved by to_world[f, k] (the instancer's
    to_world times the instance's transform times the mesh's transform inside its prototype),
    exactly as a copy of the prototype with that to_world would render: one object per row
    (its own mesh identity in the temporal and spatial similarity tests). A prototype's own
    to_world is the identity; only its instances place it.
    """

    path: str  # the PointInstancer prim
    prototype: np.ndarray  # (N,) int64, index into Scene.prototypes
    to_world: np.ndarray  # (F, N, 4, 4) per frame, or (1, N, 4, 4): the same at every frame

    @property
    def animated(self) -> bool:
        return len(self.to_world) > 1 and not np.allclose(self.to_world, self.to_world[:1])


@dataclass
class Shaping:
    """UsdLux.ShapingAPI on a rect, disk, sphere or point light (docs/conventions.md "Lights").

    With theta the angle between the light's primary axis (local -Z) and the emission direction:
    factor = (1 - smoothstep(theta, smooth_start, cutoff)) [0 beyond cutoff]
             * lerp(|cos theta|^focus, focus_tint, 1).
    """

    cone_angle_deg: float = 90.0  # shaping:cone:angle (USD's fallback is 90)
    cone_softness: float = 0.0  # shaping:cone:softness, clamped to [0, 1]
    focus: float = 0.0  # shaping:focus, < 0 read as 0
    focus_tint: np.ndarray = field(default_factory=lambda: np.zeros(3))  # shaping:focusTint


@dataclass
class Light:
    path: str
    type: str  # one of LIGHT_TYPES
    to_world: np.ndarray  # (F, 4, 4)
    radiance: np.ndarray  # (3,) rect/disk/sphere/distant(angle>0)/dome: radiance;
    #                               point: intensity (W/sr); distant with angle 0: irradiance
    width: float = 0.0  # rect
    height: float = 0.0  # rect
    radius: float = 0.0  # disk, sphere
    angle_deg: float = 0.0  # distant: full apex angle of the cone
    shaping: Shaping | None = None  # rect, disk, sphere, point: UsdLux.ShapingAPI
    # dome: a lat-long texture (H, W, 3) float32 linear RGB, row 0 = latitude +pi/2 (the OpenEXR
    # lat-long layout); None = constant `radiance`. Emitted radiance = radiance * texel.
    texture: np.ndarray | None = None
    # A light whose inputs are time-sampled (a parameter sweep, a flicker): its radiance at every
    # frame (F, 3), replacing `radiance` (frame 0's) at frame f. None: constant.
    radiance_frames: np.ndarray | None = None
    # UsdLux light linking (collection:lightLink): the prim paths of the meshes this light
    # illuminates (core/light_links.py); None: every surface.
    light_link: list[str] | None = None
    # Time-sampled shape inputs: (width, height, radius, angle_deg) at every frame (F, 4),
    # replacing the fields above (frame 0's) at frame f. None: constant.
    shape_frames: np.ndarray | None = None

    def radiance_at(self, frame: int) -> np.ndarray:
        return self.radiance if self.radiance_frames is None else self.radiance_frames[frame]

    def at(self, frame: int) -> Light:
        """The light as it is at `frame`: its radiance and shape inputs of that frame."""
        if self.radiance_frames is None and self.shape_frames is None:
            return self
        w, h, r, a = (self.width, self.height, self.radius, self.angle_deg)
        if self.shape_frames is not None:
            w, h, r, a = (float(v) for v in self.shape_frames[frame])
        return replace(
            self,
            radiance=self.radiance_at(frame),
            width=w,
            height=h,
            radius=r,
            angle_deg=a,
            radiance_frames=None,
            shape_frames=None,
        )

    @property
    def animated(self) -> bool:
        varying = self.radiance_frames is not None and not np.allclose(self.radiance_frames, self.radiance_frames[:1])
        return varying or not np.allclose(self.to_world, self.to_world[:1])


@dataclass
class VplRequest:
    """Instant radiosity (Keller 1997): paths from the lights deposit VPLs at the first bounce."""

    count: int = 256  # VPLs per frame
    clamp: float = 10.0  # geometry-term clamp (1/m^2), the usual bias/variance trade


@dataclass
class Scene:
    source: str  # file path of the stage
    resolution: tuple[int, int]  # (width, height)
    frames: int
    fps: float
    camera: Camera
    meshes: list[Mesh] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)
    vpl: VplRequest | None = None
    declared: dict[str, Any] = field(default_factory=dict)  # customLayerData["visreuse"]
    textures: list[Texture] = field(default_factory=list)
    # PointInstancer prototypes stored once (non-emissive ones; emissive prototypes stay copies
    # in `meshes`, since every emissive world triangle is its own emitter record) and the
    # instance tables that place them. Backends that cannot instance expand them to copies
    # (core.instances.expand_instances), the same image.
    prototypes: list[Mesh] = field(default_factory=list)
    instances: list[Instances] = field(default_factory=list)
    # What the loader approximated or ignored, one entry per kind:
    #   {"kind": "...", "prims": [...], "count": N, "what": "human sentence"}.
    # `--strict` turns each into an error (pipeline.usd.loader raises instead of recording).
    approximations: list[dict[str, Any]] = field(default_factory=list)

    @property
    def aspect(self) -> float:
        return self.resolution[0] / self.resolution[1]

    @property
    def animated(self) -> bool:
        return self.frames > 1 and (
            any(m.animated for m in self.meshes)
            or any(l.animated for l in self.lights)
            or any(t.animated for t in self.instances)
        )

    @property
    def camera_animated(self) -> bool:
        return self.frames > 1 and not np.allclose(self.camera.to_world, self.camera.to_world[:1])

    @property
    def shaded_meshes(self) -> list[Mesh]:
        """Every mesh whose albedo a backend shades: the placed meshes and the prototypes."""
        return self.meshes + self.prototypes

    @property
    def instance_count(self) -> int:
        return sum(len(t.prototype) for t in self.instances)

    @property
    def emissive_meshes(self) -> list[Mesh]:
        return [m for m in self.meshes if np.any(m.emission > 0)]


class SceneError(ValueError):
    """A scene the IR cannot honour. The message names the prim path and the attribute."""

    def __init__(self, prim: str, attribute: str | None, message: str):
        self.prim, self.attribute = prim, attribute
        where = f"{prim}.{attribute}" if attribute else prim
        super().__init__(f"{where}: {message}")


class UnsupportedFeature(SceneError):
    """A valid scene feature the IR cannot honour (a hair curve, an unknown light type): the
    loader records it in Scene.approximations and renders the rest (Hydra's way), or refuses it
    under --strict. Broken data stays a plain SceneError."""
