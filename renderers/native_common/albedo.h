// The shading albedo at a surface point (core/albedo.py is the readable definition, and
// tests/vectors/albedo.json the shared vectors): corner albedo interpolated with the hit's
// barycentrics (or the mesh's constant albedo) times a bilinear texture lookup at the
// interpolated uv when the mesh has a texture.
#pragma once
#include "scene_io.h"
#include "vecmath.h"

namespace vr {

// Bilinear RGB of a texture at uv (u, v): (0, 0) the bottom-left corner, row 0 the top row,
// texel centres at ((i + 0.5) / W, (j + 0.5) / H), each axis wrapped by its mode.
Vec3 textureLookup(const TextureData& texture, float u, float v);

// Barycentrics (b1, b2) of point p on triangle (v0, v1, v2), clamped into the triangle so that
// a hit a rounding error outside does not extrapolate the uvs.
void barycentrics(Vec3 p, Vec3 v0, Vec3 v1, Vec3 v2, float& b1, float& b2);

// The albedo of triangle `prim` of object `mesh` (SceneData::objectMesh: a mesh or an instance
// of a prototype) at barycentrics (1 - b1 - b2, b1, b2).
Vec3 surfaceAlbedo(const SceneData& scene, int mesh, unsigned prim, float b1, float b2);

// The radiance a mesh emits at barycentrics (1 - b1 - b2, b1, b2) of triangle `prim`: its
// emission, times its emission texture at the interpolated uv when it has one.
Vec3 surfaceEmission(const SceneData& scene, int mesh, unsigned prim, float b1, float b2);

}  // namespace vr
