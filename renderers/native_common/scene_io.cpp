#include "scene_io.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

namespace vr {
namespace {

using json = nlohmann::json;

// Checked conversions: nlohmann's get<int>() of 1e60 is undefined behaviour (the fuzzer found
// it), so every number is tested for kind and range before it is converted.
long long integer(const json& j, const std::string& what, long long lo, long long hi) {
  if (!j.is_number_integer()) throw InterchangeError(what + ": expected an integer");
  if (j.is_number_unsigned() ? j.get<unsigned long long>() > (unsigned long long)hi
                             : (j.get<long long>() < lo || j.get<long long>() > hi))
    throw InterchangeError(what + ": out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return j.get<long long>();
}

float real(const json& j, const std::string& what) {
  if (!j.is_number()) throw InterchangeError(what + ": expected a number");
  double v = j.get<double>();
  if (!std::isfinite(v) || std::fabs(v) > 3.0e38) throw InterchangeError(what + ": not a finite float");
  return float(v);
}


struct Blob {
  std::vector<char> bytes;
  const json* table = nullptr;

  // Copies buffer `name` out of scene.bin after checking dtype, shape and bounds.
  template <typename T>
  std::vector<T> get(const std::string& name, const char* dtype, size_t inner) const {
    if (!table->contains(name)) throw InterchangeError("buffer '" + name + "' is missing from 'buffers'");
    const json& e = (*table)[name];
    if (e.value("dtype", "") != dtype)
      throw InterchangeError("buffer '" + name + "': dtype " + e.value("dtype", "?") + ", expected " + dtype);
    size_t count = 1;
    for (auto& d : e.at("shape")) {
      long long v = integer(d, "buffer '" + name + "' shape", 0, 1LL << 40);
      // No buffer holds more elements than scene.bin has bytes: this also stops overflow.
      if (v > 0 && count > bytes.size() / size_t(v))
        throw InterchangeError("buffer '" + name + "': shape larger than scene.bin");
      count *= size_t(v);
    }
    size_t offset = size_t(integer(e.at("offset"), "buffer '" + name + "' offset", 0, 1LL << 40));
    size_t nbytes = size_t(integer(e.at("nbytes"), "buffer '" + name + "' nbytes", 0, 1LL << 40));
    if (nbytes != count * sizeof(T) || offset > bytes.size() || nbytes > bytes.size() - offset)
      throw InterchangeError("buffer '" + name + "': " + std::to_string(nbytes) + " bytes at " +
                             std::to_string(offset) + " do not fit its shape in a " +
                             std::to_string(bytes.size()) + "-byte scene.bin (truncated?)");
    if (inner && count % inner) throw InterchangeError("buffer '" + name + "': size not a multiple of " + std::to_string(inner));
    std::vector<T> out(count);
    if (nbytes > 0) std::memcpy(out.data(), bytes.data() + offset, nbytes);   // an empty vector's data() may be null
    return out;
  }

  // The shape of buffer `name` as listed in 'buffers' (get() checks it against the bytes).
  std::vector<long long> shape(const std::string& name) const {
    if (!table->contains(name)) throw InterchangeError("buffer '" + name + "' is missing from 'buffers'");
    std::vector<long long> out;
    for (auto& d : (*table)[name].at("shape")) out.push_back(integer(d, "buffer '" + name + "' shape", 0, 1LL << 40));
    return out;
  }

  std::vector<Mat4> matrices(const std::string& name, int frames) const {
    auto v = get<double>(name, "float64", 16);
    if (v.size() != size_t(frames) * 16)
      throw InterchangeError("buffer '" + name + "': expected " + std::to_string(frames) + " 4x4 matrices");
    std::vector<Mat4> out(frames);
    for (int f = 0; f < frames; ++f)
      for (int i = 0; i < 16; ++i) {
        double x = v[f * 16 + i];
        if (!std::isfinite(x)) throw InterchangeError("buffer '" + name + "': non-finite matrix entry");
        out[f].m[i / 4][i % 4] = x;
      }
    return out;
  }
};

Vec3 rgb(const json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 3) throw InterchangeError(what + ": expected 3 numbers");
  Vec3 v(real(j[0], what), real(j[1], what), real(j[2], what));
  if (!std::isfinite(v.x + v.y + v.z) || v.x < 0 || v.y < 0 || v.z < 0)
    throw InterchangeError(what + ": must be finite and >= 0");
  return v;
}

WrapMode wrapMode(const json& j, const std::string& what) {
  static const char* const names[] = {"repeat", "clamp", "mirror", "black"};
  if (j.is_string())
    for (int k = 0; k < 4; ++k)
      if (j.get<std::string>() == names[k]) return WrapMode(k);
  throw InterchangeError(what + ": " + j.dump() + " is not one of repeat, clamp, mirror, black");
}

TextureData readTexture(const json& t, const Blob& blob, size_t index) {
  TextureData td;
  td.path = t.value("path", "");
  const std::string what = "texture " + std::to_string(index) + " (" + td.path + ")";
  const std::string name = t.at("pixels").get<std::string>();
  std::vector<long long> shape = blob.shape(name);
  if (shape.size() != 3 || shape[2] != 3 || shape[0] < 1 || shape[1] < 1 || shape[0] > 65536 || shape[1] > 65536)
    throw InterchangeError(what + ": pixels must have shape (H, W, 3) with 1 <= H, W <= 65536");
  td.height = int(shape[0]);
  td.width = int(shape[1]);
  td.pixels = blob.get<float>(name, "float32", 3);
  for (float x : td.pixels)
    if (!std::isfinite(x) || x < 0) throw InterchangeError(what + ": pixels must be finite and >= 0");
  td.wrapS = wrapMode(t.at("wrap_s"), what + " wrap_s");
  td.wrapT = wrapMode(t.at("wrap_t"), what + " wrap_t");
  return td;
}

// Corner albedo, uvs and the texture index of a mesh: shapes against its triangle count.
void readMeshAlbedo(const json& m, const Blob& blob, size_t textureCount, MeshData& md) {
  const size_t triangles = md.indices.size() / 3;
  auto perCorner = [&](const char* key, size_t inner, bool nonNegative) {
    std::vector<float> v;
    if (!m.contains(key) || m[key].is_null()) return v;
    v = blob.get<float>(m[key].get<std::string>(), "float32", inner);
    std::vector<long long> shape = blob.shape(m[key].get<std::string>());
    if (shape.size() != 3 || size_t(shape[0]) != triangles || shape[1] != 3 || size_t(shape[2]) != inner)
      throw InterchangeError("mesh " + md.path + ": " + key + " must have shape (" + std::to_string(triangles) +
                             ", 3, " + std::to_string(inner) + "), one row per triangle");
    for (float x : v)
      if (!std::isfinite(x) || (nonNegative && x < 0))
        throw InterchangeError("mesh " + md.path + ": " + key + (nonNegative ? " must be finite and >= 0" : " must be finite"));
    return v;
  };
  md.cornerAlbedo = perCorner("corner_albedo", 3, true);
  md.uvs = perCorner("uvs", 2, false);
  if (m.contains("albedo_texture") && !m["albedo_texture"].is_null()) {
    md.albedoTexture = int(integer(m["albedo_texture"], "mesh " + md.path + " albedo_texture", 0, 1 << 30));
    if (size_t(md.albedoTexture) >= textureCount)
      throw InterchangeError("mesh " + md.path + ": albedo_texture " + std::to_string(md.albedoTexture) +
                             " out of range (the scene has " + std::to_string(textureCount) + " textures)");
    if (md.uvs.empty()) throw InterchangeError("mesh " + md.path + ": albedo_texture set but no uvs");
  }
  if (m.contains("emission_texture") && !m["emission_texture"].is_null()) {
    md.emissionTexture = int(integer(m["emission_texture"], "mesh " + md.path + " emission_texture", 0, 1 << 30));
    if (size_t(md.emissionTexture) >= textureCount || md.uvs.empty())
      throw InterchangeError("mesh " + md.path + ": emission_texture " + std::to_string(md.emissionTexture) +
                             " needs uvs and one of the scene's " + std::to_string(textureCount) + " textures");
  }
}

// "deforming_meshes" (optional): per-frame local points, F x N x 3 with N the mesh's points.
void readDeformingMeshes(const json& h, const Blob& blob, SceneData& s) {
  if (!h.contains("deforming_meshes")) return;
  for (const json& d : h.at("deforming_meshes")) {
    size_t mesh = size_t(integer(d.at("mesh"), "deforming_meshes: mesh", 0, 1LL << 31));
    if (mesh >= s.meshes.size()) throw InterchangeError("deforming_meshes: mesh " + std::to_string(mesh) + " out of range");
    MeshData& md = s.meshes[mesh];
    if (md.deforming()) throw InterchangeError("deforming_meshes: mesh " + md.path + " listed twice");
    const std::string name = d.at("points").get<std::string>();
    std::vector<long long> shape = blob.shape(name);
    if (shape.size() != 3 || shape[0] != s.frames || size_t(shape[1]) != md.positions.size() || shape[2] != 3)
      throw InterchangeError("deforming_meshes: mesh " + md.path + " points must have shape (frames, " +
                             std::to_string(md.positions.size()) + ", 3)");
    auto p = blob.get<float>(name, "float32", 3);
    md.pointsPerFrame.resize(size_t(s.frames));
    for (size_t f = 0, k = 0; f < size_t(s.frames); ++f)
      for (size_t v = 0; v < md.positions.size(); ++v, k += 3) {
        if (!std::isfinite(p[k] + p[k + 1] + p[k + 2]))
          throw InterchangeError("deforming_meshes: mesh " + md.path + ": non-finite point");
        md.pointsPerFrame[f].emplace_back(p[k], p[k + 1], p[k + 2]);
      }
    bool varies = false;   // points equal at every frame: a rigid mesh after all (built once)
    for (const auto& points : md.pointsPerFrame)
      varies = varies || std::memcmp(points.data(), md.pointsPerFrame[0].data(), points.size() * sizeof(Vec3)) != 0;
    if (!varies) {
      md.positions = md.pointsPerFrame[0];
      md.pointsPerFrame.clear();
    }
  }
}

// Instance tables: prototype indices in range, one or `frames` matrices per row, no emitters.
void readInstances(const json& tables, const Blob& blob, SceneData& s) {
  for (const json& t : tables) {
    InstanceTable it;
    it.path = t.value("path", "");
    const std::string what = "instances " + it.path;
    it.prototype = blob.get<uint32_t>(t.at("prototype").get<std::string>(), "uint32", 0);
    for (uint32_t p : it.prototype) {
      if (p >= s.prototypes.size())
        throw InterchangeError(what + ": prototype " + std::to_string(p) + " out of range (" +
                               std::to_string(s.prototypes.size()) + " prototypes)");
      const Vec3& e = s.prototypes[p].emission;
      if (e.x > 0 || e.y > 0 || e.z > 0) throw InterchangeError(what + ": an emissive prototype cannot be instanced");
    }
    const std::string name = t.at("to_world").get<std::string>();
    std::vector<long long> shape = blob.shape(name);
    if (shape.size() != 4 || (shape[0] != 1 && shape[0] != s.frames) || size_t(shape[1]) != it.prototype.size() ||
        shape[2] != 4 || shape[3] != 4)
      throw InterchangeError(what + ": to_world must have shape (1 or frames, rows, 4, 4)");
    it.frames = int(shape[0]);
    it.toWorld = blob.matrices(name, int(it.frames * it.prototype.size()));
    if (s.objectCount() + it.prototype.size() > (1u << 31))
      throw InterchangeError(what + ": more than 2^31 objects");
    for (uint32_t r = 0; r < it.prototype.size(); ++r) s.instanceRows.emplace_back(uint32_t(s.instances.size()), r);
    s.instances.push_back(std::move(it));
  }
}

// The interchange's camera: per-frame matrices and lens (docs/interchange.md "camera").
CameraData readCamera(const json& c, const Blob& blob, int frames) {
  CameraData cam;
  cam.path = c.value("path", "");
  cam.tanHalfFovY = real(c.at("tan_half_fov_y"), "camera.tan_half_fov_y");
  cam.nearClip = real(c.at("near"), "camera.near");
  cam.farClip = real(c.at("far"), "camera.far");
  if (!(cam.tanHalfFovY > 0) || !std::isfinite(cam.tanHalfFovY)) throw InterchangeError("camera.tan_half_fov_y must be > 0");
  cam.toWorld = blob.matrices(c.at("to_world").get<std::string>(), frames);
  const std::string projection = c.value("projection", "perspective");
  if (projection != "perspective" && projection != "orthographic")
    throw InterchangeError("camera.projection: '" + projection + "' is not perspective or orthographic");
  cam.orthographic = projection == "orthographic";
  cam.lens.assign(size_t(frames), Lens{cam.tanHalfFovY, 0, 0});
  if (!c.contains("lens")) return cam;
  auto v = blob.get<double>(c.at("lens").get<std::string>(), "float64", 3);
  if (v.size() != size_t(frames) * 3) throw InterchangeError("camera.lens: expected 3 numbers a frame");
  for (int f = 0; f < frames; ++f) {
    Lens& l = cam.lens[size_t(f)];
    l = Lens{float(v[3 * f]), float(v[3 * f + 1]), float(v[3 * f + 2])};
    if (!(l.tanHalfFovY > 0) || !std::isfinite(l.tanHalfFovY) || !std::isfinite(l.shiftX) || !std::isfinite(l.shiftY))
      throw InterchangeError("camera.lens: frame " + std::to_string(f) + " needs tan_half_fov_y > 0 and finite shifts");
  }
  return cam;
}

}  // namespace

bool InstanceTable::animated() const {
  const size_t rows = prototype.size();
  for (size_t i = rows; i < toWorld.size(); ++i)   // frame f's row r against frame 0's
    if (std::memcmp(&toWorld[i], &toWorld[i % rows], sizeof(Mat4)) != 0) return true;
  return false;
}

const MeshData& SceneData::objectMesh(size_t object) const {
  if (object < meshes.size()) return meshes[object];
  const auto& [table, row] = instanceRows[object - meshes.size()];
  return prototypes[instances[table].prototype[row]];
}

const Mat4& SceneData::objectToWorld(size_t object, int frame) const {
  if (object < meshes.size()) return meshes[object].toWorld[frame];
  const auto& [table, row] = instanceRows[object - meshes.size()];
  return instances[table].at(row, frame);
}

bool MeshData::animated() const {
  if (deforming()) return true;
  for (const Mat4& m : toWorld)
    if (std::memcmp(&m, &toWorld[0], sizeof(Mat4)) != 0) return true;
  return false;
}

TextureData vectorTexture(const json& t) {
  TextureData td;
  td.width = t.at("width").get<int>();
  td.height = t.at("height").get<int>();
  td.pixels = t.at("pixels").get<std::vector<float>>();
  td.wrapS = wrapMode(t.at("wrap_s"), "vector texture wrap_s");
  td.wrapT = wrapMode(t.at("wrap_t"), "vector texture wrap_t");
  return td;
}

SceneData readScene(const std::string& folder) {
  std::ifstream hf(folder + "/scene.json");
  if (!hf) throw InterchangeError(folder + "/scene.json: cannot open");
  std::string text((std::istreambuf_iterator<char>(hf)), {});
  std::ifstream bf(folder + "/scene.bin", std::ios::binary);
  if (!bf) throw InterchangeError(folder + "/scene.bin: cannot open");
  std::vector<char> blob((std::istreambuf_iterator<char>(bf)), {});
  return parseScene(text, std::move(blob), folder);
}

SceneData parseScene(const std::string& headerText, std::vector<char> bytes, const std::string& folder) {
  json h;
  try {
    h = json::parse(headerText);
  } catch (const json::exception& e) {
    throw InterchangeError(folder + "/scene.json: not valid JSON (" + std::string(e.what()) + ")");
  }
  try {
    if (!h.is_object()) throw InterchangeError("scene.json: not a JSON object");
    if (h.value("format", "") != "visreuse-scene")
      throw InterchangeError("scene.json: format is not 'visreuse-scene'");
    if (h.value("version", -1) != kInterchangeVersion)
      throw InterchangeError("scene.json: version " + h.value("version", json(-1)).dump() +
                             ", this reader takes " + std::to_string(kInterchangeVersion));
    Blob blob;
    blob.bytes = std::move(bytes);
    blob.table = &h.at("buffers");
    if (!blob.table->is_object()) throw InterchangeError("scene.json: 'buffers' is not an object");

    SceneData s;
    s.sceneHash = h.value("scene_hash", "");
    s.source = h.value("source", "");
    s.width = int(integer(h.at("resolution").at(0), "scene.json: resolution", 1, 16384));
    s.height = int(integer(h.at("resolution").at(1), "scene.json: resolution", 1, 16384));
    s.frames = int(integer(h.at("frames"), "scene.json: frames", 1, 1000000));
    if (s.width < 1 || s.height < 1 || s.width > 16384 || s.height > 16384 ||
        double(s.width) * s.height > 7680.0 * 4320.0)
      throw InterchangeError("scene.json: resolution out of range (at most 16384 a side and 7680x4320 pixels)");
    if (s.frames < 1) throw InterchangeError("scene.json: frames must be >= 1");

    s.camera = readCamera(h.at("camera"), blob, s.frames);

    if (h.contains("textures"))
      for (const json& t : h.at("textures")) s.textures.push_back(readTexture(t, blob, s.textures.size()));
    for (const char* list : {"meshes", "prototypes"}) {   // prototypes: optional, the same entries
    if (std::string(list) == "prototypes" && !h.contains(list)) continue;
    for (const json& m : h.at(list)) {
      MeshData md;
      md.path = m.value("path", "");
      auto p = blob.get<float>(m.at("positions").get<std::string>(), "float32", 3);
      for (size_t i = 0; i < p.size(); i += 3) {
        if (!std::isfinite(p[i] + p[i + 1] + p[i + 2]))
          throw InterchangeError("mesh " + md.path + ": non-finite position");
        md.positions.emplace_back(p[i], p[i + 1], p[i + 2]);
      }
      md.indices = blob.get<uint32_t>(m.at("indices").get<std::string>(), "uint32", 3);
      for (uint32_t i : md.indices)
        if (i >= md.positions.size()) throw InterchangeError("mesh " + md.path + ": index out of range");
      md.toWorld = blob.matrices(m.at("to_world").get<std::string>(), s.frames);
      md.albedo = rgb(m.at("albedo"), "mesh " + md.path + " albedo");
      md.emission = rgb(m.at("emission"), "mesh " + md.path + " emission");
      md.leftHanded = m.value("left_handed", false);
      md.lightLinks = uint32_t(integer(m.value("light_links", json(0)), "mesh light_links", 0, 0x7fffffff));
      readMeshAlbedo(m, blob, s.textures.size(), md);
      (std::string(list) == "meshes" ? s.meshes : s.prototypes).push_back(std::move(md));
    }
    }
    if (h.contains("instances")) readInstances(h.at("instances"), blob, s);
    readDeformingMeshes(h, blob, s);

    const json& e = h.at("emitters");
    if (integer(e.at("record_floats"), "emitters.record_floats", 0, 1 << 20) != kEmitterFloats)
      throw InterchangeError("emitters.record_floats must be " + std::to_string(kEmitterFloats));
    s.emitterCount = int(integer(e.at("count"), "emitters.count", 0, 100000000));
    auto all = blob.get<float>(e.at("buffer").get<std::string>(), "float32", kEmitterFloats);
    size_t per = size_t(s.emitterCount) * kEmitterFloats;
    if (all.size() != per * s.frames) throw InterchangeError("emitters: buffer size != frames * count * " + std::to_string(kEmitterFloats));
    for (float x : all)
      if (!std::isfinite(x)) throw InterchangeError("emitters: non-finite value");
    for (int f = 0; f < s.frames; ++f) s.emitters.emplace_back(all.begin() + f * per, all.begin() + (f + 1) * per);
    const json& env = h.at("environment");
    if (integer(env.at("texel_floats"), "environment.texel_floats", 0, 1 << 20) != kTexelFloats)
      throw InterchangeError("environment.texel_floats must be " + std::to_string(kTexelFloats));
    s.environment = blob.get<float>(env.at("buffer").get<std::string>(), "float32", kTexelFloats);
    if (s.environment.size() != size_t(integer(env.at("count"), "environment.count", 0, 1 << 28)) * kTexelFloats)
      throw InterchangeError("environment: buffer size != count * " + std::to_string(kTexelFloats));
    for (float x : s.environment)
      if (!std::isfinite(x)) throw InterchangeError("environment: non-finite value");
    for (const auto& frame : s.emitters)   // a dome's texels must lie in the table (type 7: p = offset, W, H)
      for (int i = 0; i < s.emitterCount; ++i) {
        const float* r = &frame[size_t(i) * kEmitterFloats];
        if (r[0] != 7.0f) continue;   // compared as a float: a huge value must not be cast to int
        double off = r[1], w = r[2], hh = r[3];
        if (off < 0 || w < 0 || hh < 0 || (w == 0) != (hh == 0) ||
            off + w * hh > double(s.environment.size() / kTexelFloats))
          throw InterchangeError("emitters: dome record " + std::to_string(i) + " points outside the environment table");
      }
    for (const auto& frame : s.emitters)   // a textured triangle's texture must exist (type 5, slots 30, 31)
      for (int i = 0; i < s.emitterCount; ++i) {
        const float* r = &frame[size_t(i) * kEmitterFloats];
        if (r[0] == 5.0f && r[31] != 0 && !(r[30] >= 0 && r[30] < float(s.textures.size()) && r[30] == std::floor(r[30])))
          throw InterchangeError("emitters: textured triangle record " + std::to_string(i) + " names no texture of the scene");
      }

    if (h.contains("vpl") && !h["vpl"].is_null()) {
      s.vplCount = int(integer(h["vpl"].at("count"), "vpl.count", 1, 1000000));
      s.vplClamp = real(h["vpl"].at("clamp"), "vpl.clamp");
      if (s.vplCount < 1 || s.vplCount > 1000000 || !(s.vplClamp > 0))
        throw InterchangeError("vpl: count in [1, 1e6] and clamp > 0 required");
    }
    return s;
  } catch (const json::exception& e) {
    throw InterchangeError(folder + "/scene.json: missing or mistyped key (" + std::string(e.what()) + ")");
  }
}

}  // namespace vr
