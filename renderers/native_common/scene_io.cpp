#include "scene_io.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

namespace vr {
namespace {

using json = nlohmann::json;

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
      long v = d.get<long>();
      if (v < 0) throw InterchangeError("buffer '" + name + "': negative shape");
      count *= size_t(v);
    }
    size_t offset = e.at("offset").get<size_t>(), nbytes = e.at("nbytes").get<size_t>();
    if (nbytes != count * sizeof(T) || offset > bytes.size() || nbytes > bytes.size() - offset)
      throw InterchangeError("buffer '" + name + "': " + std::to_string(nbytes) + " bytes at " +
                             std::to_string(offset) + " do not fit its shape in a " +
                             std::to_string(bytes.size()) + "-byte scene.bin (truncated?)");
    if (inner && count % inner) throw InterchangeError("buffer '" + name + "': size not a multiple of " + std::to_string(inner));
    std::vector<T> out(count);
    std::memcpy(out.data(), bytes.data() + offset, nbytes);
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
  Vec3 v(j[0].get<float>(), j[1].get<float>(), j[2].get<float>());
  if (!std::isfinite(v.x + v.y + v.z) || v.x < 0 || v.y < 0 || v.z < 0)
    throw InterchangeError(what + ": must be finite and >= 0");
  return v;
}

}  // namespace

bool MeshData::animated() const {
  for (const Mat4& m : toWorld)
    if (std::memcmp(&m, &toWorld[0], sizeof(Mat4)) != 0) return true;
  return false;
}

SceneData readScene(const std::string& folder) {
  std::ifstream hf(folder + "/scene.json");
  if (!hf) throw InterchangeError(folder + "/scene.json: cannot open");
  json h;
  try {
    h = json::parse(hf);
  } catch (const json::exception& e) {
    throw InterchangeError(folder + "/scene.json: not valid JSON (" + std::string(e.what()) + ")");
  }
  try {
    if (h.value("format", "") != "visreuse-scene")
      throw InterchangeError("scene.json: format is not 'visreuse-scene'");
    if (h.value("version", -1) != kInterchangeVersion)
      throw InterchangeError("scene.json: version " + h.value("version", json(-1)).dump() +
                             ", this reader takes " + std::to_string(kInterchangeVersion));
    std::ifstream bf(folder + "/scene.bin", std::ios::binary);
    if (!bf) throw InterchangeError(folder + "/scene.bin: cannot open");
    Blob blob;
    blob.bytes.assign(std::istreambuf_iterator<char>(bf), {});
    blob.table = &h.at("buffers");

    SceneData s;
    s.sceneHash = h.value("scene_hash", "");
    s.source = h.value("source", "");
    s.width = h.at("resolution").at(0).get<int>();
    s.height = h.at("resolution").at(1).get<int>();
    s.frames = h.at("frames").get<int>();
    if (s.width < 1 || s.height < 1 || s.width > 16384 || s.height > 16384)
      throw InterchangeError("scene.json: resolution out of range");
    if (s.frames < 1) throw InterchangeError("scene.json: frames must be >= 1");

    const json& c = h.at("camera");
    s.camera.path = c.value("path", "");
    s.camera.tanHalfFovY = c.at("tan_half_fov_y").get<float>();
    s.camera.nearClip = c.at("near").get<float>();
    s.camera.farClip = c.at("far").get<float>();
    if (!(s.camera.tanHalfFovY > 0) || !std::isfinite(s.camera.tanHalfFovY))
      throw InterchangeError("camera.tan_half_fov_y must be > 0");
    s.camera.toWorld = blob.matrices(c.at("to_world").get<std::string>(), s.frames);

    for (const json& m : h.at("meshes")) {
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
      s.meshes.push_back(std::move(md));
    }

    const json& e = h.at("emitters");
    if (e.at("record_floats").get<int>() != kEmitterFloats)
      throw InterchangeError("emitters.record_floats must be " + std::to_string(kEmitterFloats));
    s.emitterCount = e.at("count").get<int>();
    auto all = blob.get<float>(e.at("buffer").get<std::string>(), "float32", kEmitterFloats);
    size_t per = size_t(s.emitterCount) * kEmitterFloats;
    if (all.size() != per * s.frames) throw InterchangeError("emitters: buffer size != frames * count * 20");
    for (float x : all)
      if (!std::isfinite(x)) throw InterchangeError("emitters: non-finite value");
    for (int f = 0; f < s.frames; ++f) s.emitters.emplace_back(all.begin() + f * per, all.begin() + (f + 1) * per);

    if (h.contains("vpl") && !h["vpl"].is_null()) {
      s.vplCount = h["vpl"].at("count").get<int>();
      s.vplClamp = h["vpl"].at("clamp").get<float>();
      if (s.vplCount < 1 || !(s.vplClamp > 0)) throw InterchangeError("vpl: count >= 1 and clamp > 0 required");
    }
    return s;
  } catch (const json::exception& e) {
    throw InterchangeError(folder + "/scene.json: missing or mistyped key (" + std::string(e.what()) + ")");
  }
}

}  // namespace vr
