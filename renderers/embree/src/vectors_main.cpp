// visreuse-embree-vectors FILE: runs the shared resampling test vectors (tests/vectors/) through
// this backend's resampling code and prints what it computed, one JSON result per case.
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "resampling.h"

using namespace vr;
using json = nlohmann::json;

static MisMode misMode(const std::string& s) {
  if (s == "balance") return MisMode::Balance;
  if (s == "pairwise") return MisMode::Pairwise;
  if (s == "1/M") return MisMode::OneOverM;
  throw std::invalid_argument("unknown mis " + s);
}

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: visreuse-embree-vectors FILE.json\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  json doc = json::parse(in);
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
