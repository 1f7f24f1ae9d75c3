#include "instances.h"

#include <utility>

namespace vr {

void expandInstances(SceneData& scene) {
  scene.meshes.reserve(scene.meshes.size() + scene.instanceRows.size());
  for (const auto& [table, row] : scene.instanceRows) {
    const InstanceTable& t = scene.instances[table];
    MeshData copy = scene.prototypes[t.prototype[row]];
    copy.path += "#" + t.path + "#" + std::to_string(row);
    copy.prototype = int(t.prototype[row]);
    for (int f = 0; f < int(copy.toWorld.size()); ++f) copy.toWorld[f] = t.at(row, f);
    scene.meshes.push_back(std::move(copy));
  }
  scene.prototypes.clear();
  scene.instances.clear();
  scene.instanceRows.clear();
}

}  // namespace vr
