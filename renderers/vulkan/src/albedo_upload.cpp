#include "albedo_upload.h"

#include <cstring>
#include <stdexcept>

#include "gpu_params.h"

namespace vr {
namespace {

static_assert(WRAP_REPEAT == int(WrapMode::Repeat) && WRAP_CLAMP == int(WrapMode::Clamp) &&
              WRAP_MIRROR == int(WrapMode::Mirror) && WRAP_BLACK == int(WrapMode::Black),
              "gpu_params.h WRAP_* = scene_io.h WrapMode");

float bits(int i) {
  float f;
  std::memcpy(&f, &i, 4);
  return f;
}

// Appends `values` and returns their offset (-1 and nothing appended when empty).
int append(std::vector<float>& out, const std::vector<float>& values) {
  if (values.empty()) return -1;
  if (out.size() + values.size() >= size_t(1) << 31) throw std::runtime_error("albedo data exceeds 2^31 floats");
  int offset = int(out.size());
  out.insert(out.end(), values.begin(), values.end());
  return offset;
}

}  // namespace

std::vector<float> packAlbedo(const SceneData& scene) {
  const size_t meshes = scene.meshes.size(), textures = scene.textures.size();
  std::vector<float> out(ALBEDO_MESH_WORDS * meshes + ALBEDO_TEXTURE_WORDS * textures, 0.0f);
  for (size_t m = 0; m < meshes; ++m) {
    const MeshData& md = scene.meshes[m];
    float* header = nullptr;
    int corners = append(out, md.cornerAlbedo), uvs = append(out, md.uvs);
    header = &out[ALBEDO_MESH_WORDS * m];
    header[0] = bits(corners);
    header[1] = bits(uvs);
    header[2] = bits(md.albedoTexture);
    header[3] = bits(md.emissionTexture);   // a textured emitter (shaders/albedo.glsl surfaceEmission)
  }
  for (size_t t = 0; t < textures; ++t) {
    const TextureData& td = scene.textures[t];
    int texels = append(out, td.pixels);
    float* header = &out[ALBEDO_MESH_WORDS * meshes + ALBEDO_TEXTURE_WORDS * t];
    header[0] = bits(texels);
    header[1] = bits(td.width);
    header[2] = bits(td.height);
    header[3] = bits(int(td.wrapS) + 4 * int(td.wrapT));
  }
  if (out.empty()) out.push_back(0.0f);   // a buffer of size 0 cannot be bound
  return out;
}

}  // namespace vr
