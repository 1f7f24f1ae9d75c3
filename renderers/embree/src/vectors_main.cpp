// visreuse-embree-vectors FILE: runs the shared test vectors (tests/vectors/) through this
// backend's code and prints what it computed, one JSON result per case: resampling.json through
// the resampling code, albedo.json (a file of "kind": "albedo") through native_common/albedo.cpp.
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "albedo.h"
#include "emitter_vectors.h"
#include "resampling.h"

using namespace vr;
using json = nlohmann::json;

static MisMode misMode(const std::string& s) {
  if (s == "balance") return MisMode::Balance;
  if (s == "pairwise") return MisMode::Pairwise;
  if (s == "1/M") return MisMode::OneOverM;
  throw std::invalid_argument("unknown mis " + s);
}

// Each albedo case as a one-triangle mesh of a scene holding the file's textures.
static json albedoResults(const json& doc) {
  SceneData scene;
  for (const json& t : doc.at("textures")) {
    TextureData td;
    td.width = t.at("width").get<int>();
    td.height = t.at("height").get<int>();
    td.pixels = t.at("pixels").get<std::vector<float>>();
    const std::string modes[] = {"repeat", "clamp", "mirror", "black"};
    for (int k = 0; k < 4; ++k) {
      if (t.at("wrap_s") == modes[k]) td.wrapS = WrapMode(k);
      if (t.at("wrap_t") == modes[k]) td.wrapT = WrapMode(k);
    }
    scene.textures.push_back(td);
  }
  json results = json::array();
  for (const json& c : doc.at("cases")) {
    MeshData m;
    m.indices = {0, 1, 2};
    m.albedo = Vec3(c.at("albedo")[0].get<float>(), c.at("albedo")[1].get<float>(), c.at("albedo")[2].get<float>());
    if (!c.at("corner_albedo").is_null())
      for (const json& corner : c.at("corner_albedo"))
        for (const json& x : corner) m.cornerAlbedo.push_back(x.get<float>());
    if (!c.at("uvs").is_null())
      for (const json& corner : c.at("uvs"))
        for (const json& x : corner) m.uvs.push_back(x.get<float>());
    m.albedoTexture = c.at("texture").is_null() ? -1 : c.at("texture").get<int>();
    scene.meshes = {m};
    Vec3 a = surfaceAlbedo(scene, 0, 0, c.at("barycentrics")[1].get<float>(), c.at("barycentrics")[2].get<float>());
    results.push_back({{"rgb", {a.x, a.y, a.z}}});
  }
  return results;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: visreuse-embree-vectors FILE.json\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  json doc = json::parse(in);
  if (doc.value("kind", "") == "albedo") {
    std::cout << albedoResults(doc).dump() << "\n";
    return 0;
  }
  if (doc.value("kind", "") == "emitters") {
    std::cout << emitterVectorResults(doc).dump() << "\n";
    return 0;
  }
  json results = json::array();
  for (const json& c : doc.at("cases")) {
    json r;
    if (c.at("kind") == "initial") {
      std::vector<float> pHat = c.at("p_hat").get<std::vector<float>>();
      std::vector<float> pSrc = c.at("p_src").get<std::vector<float>>();
      std::vector<float> u = c.at("random").get<std::vector<float>>();
      RisStream s = selectInitial(pHat.data(), pSrc.data(), u.data(), int(pHat.size()));
      r["selected"] = s.selected;
      r["weight_sum"] = s.weightSum;
      r["W"] = s.selected >= 0 ? s.weightSum / pHat[s.selected] : 0.0f;
    } else {
      CandidateSet set;
      for (const json& k : c.at("candidates")) {
        Reservoir res;
        res.y.emitter = k.at("sample").get<int>();
        res.W = k.at("W").get<float>();
        res.M = k.at("M").get<float>();
        res.vbar = k.at("vbar").get<float>();
        res.C = Vec3(k.at("C")[0].get<float>(), k.at("C")[1].get<float>(), k.at("C")[2].get<float>());
        set.add(res, nullptr, nullptr);
      }
      TargetMatrix p;
      for (int i = 0; i < set.count; ++i)
        for (int k = 0; k < set.count; ++k) p[i][k] = c.at("targets")[i][k].get<float>();
      std::vector<float> u = c.at("random").get<std::vector<float>>();
      VisibilityCombine combine = c.at("combine") == "wis" ? VisibilityCombine::WeightedAverage
                                                           : VisibilityCombine::SelectedCandidate;
      Reservoir out = resampleWithTargets(set, p, misMode(c.at("mis")), combine, u.data());
      int selected = -1;
      for (int i = 0; i < set.count; ++i)
        if (!out.y.empty() && set.reservoir[i].y.emitter == out.y.emitter) selected = i;
      r["selected"] = selected;
      r["sample"] = out.y.emitter;
      r["W"] = out.W;
      r["M"] = out.M;
      r["vbar"] = out.vbar;
      r["C"] = {out.C.x, out.C.y, out.C.z};
    }
    results.push_back(r);
  }
  std::cout << results.dump() << "\n";
  return 0;
}
