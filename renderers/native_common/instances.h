// Instance tables expanded to copies, for a backend that does not instance (the Vulkan binary):
// the same objects in the same order as an instancing backend numbers them, so the same image.
#pragma once
#include "scene_io.h"

namespace vr {

// Appends one mesh per instance row (its prototype's arrays copied, its row's transform per
// frame, MeshData::prototype naming its prototype so that a traversal can share its geometry)
// after scene.meshes, table by table, and empties prototypes, instances, instanceRows.
void expandInstances(SceneData& scene);

}  // namespace vr
