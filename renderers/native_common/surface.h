// A shading point of the G-buffer: what p_hat and f need, plus what reprojection and the
// neighbour similarity test need.
#pragma once
#include <cstdint>

#include "vecmath.h"

namespace vr {

struct Surface {
  bool valid = false;
  Vec3 position;
  Vec3 normal;        // geometric, flipped to face the camera (two-sided Lambertian)
  Vec3 albedo;
  Vec3 emission;      // radiance seen by the camera (front face of an emissive mesh)
  float viewDepth = 0;
  int mesh = -1;      // the object (SceneData::objectMesh): a mesh, or an instance row after them
  uint32_t lightLinks = 0;   // its mesh's link groups (MeshData::lightLinks)
  Vec3 localPosition; // in the object's local space, for object-motion reprojection
};

}  // namespace vr
