#include "emitter_vectors.h"

#include <vector>

#include "emitters.h"

namespace vr {
namespace {

Vec3 vec3(const nlohmann::json& a) { return Vec3(a[0].get<float>(), a[1].get<float>(), a[2].get<float>()); }
nlohmann::json array(Vec3 v) { return {v.x, v.y, v.z}; }

}  // namespace

nlohmann::json emitterVectorResults(const nlohmann::json& doc) {
  std::vector<Emitter> emitters;
  for (const auto& r : doc.at("records")) {
    std::vector<float> rec = r.get<std::vector<float>>();
    emitters.push_back(Emitter::fromRecord(rec.data()));
  }
  std::vector<float> texels;
  for (const auto& t : doc.at("texels"))
    for (const auto& x : t) texels.push_back(x.get<float>());
  const float* tex = texels.empty() ? nullptr : texels.data();
  std::vector<TextureData> textures;   // textured emitter triangles' (docs/interchange.md slots 20-25, 30, 31)
  for (const auto& t : doc.value("textures", nlohmann::json::array())) textures.push_back(vectorTexture(t));
  const EmitterSet set(emitters, 10.0f, nullptr, &textures);
  nlohmann::json results = nlohmann::json::array();
  for (const auto& c : doc.at("cases")) {
    const Emitter& e = emitters.at(c.at("emitter").get<size_t>());
    const std::string kind = c.at("kind");
    if (kind == "shaping") {
      results.push_back(array(shapingFactor(e, vec3(c.at("dir")))));
    } else if (kind == "dome") {
      DomeDirection d = domeDirection(e, tex, c.at("u").get<float>(), c.at("v").get<float>());
      results.push_back({{"dir", array(d.dir)}, {"radiance", array(d.radiance)}, {"pdf", d.pdf}});
    } else if (kind == "sphere") {   // a point drawn from x (or given), and its area pdf there
      const Vec3 x = vec3(c.at("x"));
      LightSample y{c.at("emitter").get<int>(), c.at("u").get<float>(), c.at("v").get<float>()};
      SphereCone cone;
      if (c.at("sampled").get<bool>() && sphereCone(e, x, cone)) sampleVisibleSphere(cone, y.u, y.v, y.u, y.v);
      const Vec3 q = set.pointOn(y);
      results.push_back({{"point", array(q)}, {"pdf", spherePointPdf(e, x, q)}});
    } else if (kind == "textured") {
      LightSample y;
      y.emitter = c.at("emitter").get<int>();
      y.u = c.at("u").get<float>();
      y.v = c.at("v").get<float>();
      results.push_back(array(set.radianceAt(y)));
    } else {
      results.push_back(array(domeRadiance(e, tex, vec3(c.at("dir")))));
    }
  }
  return results;
}

}  // namespace vr
