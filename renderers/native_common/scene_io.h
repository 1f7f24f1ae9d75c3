// Reader of the interchange (docs/interchange.md). Validates format, version and every buffer
// against scene.bin before anything renders; errors name the key or buffer.
#pragma once
#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "vecmath.h"

namespace vr {

struct InterchangeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

constexpr int kInterchangeVersion = 3;
constexpr int kEmitterFloats = 32;
constexpr int kTexelFloats = 8;     // environment texels (core/environment.py)

// Texture wrap modes, in the order of core/ir.py's WRAP_MODES (and renderers/vulkan/shaders/albedo.glsl's).
enum class WrapMode { Repeat = 0, Clamp = 1, Mirror = 2, Black = 3 };

struct TextureData {
  std::string path;
  int width = 0, height = 0;
  std::vector<float> pixels;    // height x width x RGB, row 0 the image's top row, linear
  WrapMode wrapS = WrapMode::Repeat, wrapT = WrapMode::Repeat;
};

struct MeshData {
  std::string path;
  std::vector<Vec3> positions;            // local
  std::vector<uint32_t> indices;          // 3 per triangle
  std::vector<Mat4> toWorld;              // per frame
  Vec3 albedo, emission;
  bool leftHanded = false;
  uint32_t lightLinks = 0;                // bit g - 1: link group g illuminates it (core/light_links.py)
  // Spatially varying albedo (core/albedo.py): empty / -1 when the mesh has none.
  std::vector<float> cornerAlbedo;        // 9 per triangle: RGB of its 3 corners
  std::vector<float> uvs;                 // 6 per triangle: uv of its 3 corners
  int albedoTexture = -1;                 // index into SceneData::textures
  int prototype = -1;                     // a copy made by expandInstances: its prototype (shared geometry)
  int emissionTexture = -1;               // a textured emitter: emission x this texture at the uv
  // A deforming mesh's local points at every frame (interchange "deforming_meshes"); empty for
  // a rigid mesh, whose points are `positions` at every frame (the reader drops points that
  // never change, so deforming() means they vary).
  std::vector<std::vector<Vec3>> pointsPerFrame;
  const std::vector<Vec3>& framePositions(int frame) const {
    return pointsPerFrame.empty() ? positions : pointsPerFrame[size_t(frame)];
  }
  bool deforming() const { return !pointsPerFrame.empty(); }
  bool animated() const;   // moves or deforms between frames
};

// One instance table (interchange version 3): row r renders prototypes[prototype[r]] placed by
// toWorld[f * count + r], f the stage frame, or f = 0 at every frame when frames == 1.
struct InstanceTable {
  std::string path;                       // the PointInstancer prim
  int frames = 1;                         // 1 (static) or the scene's frame count
  std::vector<uint32_t> prototype;        // per row
  std::vector<Mat4> toWorld;              // frames x rows
  bool animated() const;
  const Mat4& at(uint32_t row, int frame) const {
    return toWorld[size_t(frames == 1 ? 0 : frame) * prototype.size() + row];
  }
};

// A frame's projection: tan of the half vertical field of view and the shift of the film window
// (aperture offsets) in units of the half image (docs/interchange.md "camera").
struct Lens {
  float tanHalfFovY = 0.5f, shiftX = 0, shiftY = 0;
};

struct CameraData {
  std::string path;
  std::vector<Mat4> toWorld;
  std::vector<Lens> lens;   // one a frame (the interchange's `lens`, else tan_half_fov_y unshifted)
  bool orthographic = false;   // parallel rays; lens.tanHalfFovY is then the view's half height
  float tanHalfFovY = 0.5f, nearClip = 0.01f, farClip = 1e6f;
};

struct SceneData {
  std::string sceneHash, source;
  int width = 0, height = 0, frames = 1;
  CameraData camera;
  std::vector<MeshData> meshes;
  // Instancing (optional): prototypes are placed only by instance rows (their toWorld is the
  // identity). Objects are numbered meshes first, then the rows of every table in order: a hit
  // or a shading point names its object (objectMesh, objectToWorld below).
  std::vector<MeshData> prototypes;
  std::vector<InstanceTable> instances;
  std::vector<std::pair<uint32_t, uint32_t>> instanceRows;   // object - meshes.size() -> (table, row)
  size_t objectCount() const { return meshes.size() + instanceRows.size(); }
  const MeshData& objectMesh(size_t object) const;
  const Mat4& objectToWorld(size_t object, int frame) const;
  std::vector<TextureData> textures;
  std::vector<std::vector<float>> emitters;   // per frame: count * kEmitterFloats
  int emitterCount = 0;
  std::vector<float> environment;              // dome texels: count * kTexelFloats
  int vplCount = 0;                            // 0: no instant radiosity
  float vplClamp = 10.0f;
};

// A texture written inline in a test-vector file (tests/vectors/*.json: width, height, pixels,
// wrap_s, wrap_t), as the vector binaries of both backends read it.
TextureData vectorTexture(const nlohmann::json& t);

SceneData readScene(const std::string& folder);
// The same from memory: `where` names the source in messages (the fuzzer enters here).
SceneData parseScene(const std::string& headerText, std::vector<char> blob, const std::string& where);

}  // namespace vr
