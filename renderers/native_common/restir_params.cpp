#include "restir_params.h"

#include <cmath>
#include <stdexcept>

namespace vr {
namespace {

struct MethodName { Method m; const char* id; };
constexpr MethodName kMethods[] = {
    {Method::Restir, "restir"}, {Method::Bitterli2020, "bitterli2020"}, {Method::Wyman2021, "wyman2021"},
    {Method::Tokuyoshi2024, "tokuyoshi2024"}, {Method::Tokuyoshi2024Bitterli, "tokuyoshi2024+bitterli2020"},
    {Method::Tokuyoshi2024Rgb, "tokuyoshi2024-rgb"}, {Method::Reference, "reference"}};

[[noreturn]] void bad(const std::string& key, const std::string& value, const char* what) {
  throw std::invalid_argument("parameter " + key + "=" + value + ": expected " + what);
}

double number(const std::string& key, const std::string& value) {
  try {
    size_t used = 0;
    double v = std::stod(value, &used);
    if (used != value.size() || !std::isfinite(v)) bad(key, value, "a finite number");
    return v;
  } catch (const std::logic_error&) {
    bad(key, value, "a number");
  }
}

int integer(const std::string& key, const std::string& value, int lo) {
  double v = number(key, value);
  if (v != std::floor(v) || v < lo || v > 1e6) bad(key, value, lo == 0 ? "an integer >= 0" : "an integer >= 1");
  return int(v);
}

}  // namespace

bool parseMethod(const std::string& id, Method& out) {
  for (auto& m : kMethods)
    if (id == m.id) { out = m.m; return true; }
  return false;
}

const char* methodId(Method m) {
  for (auto& k : kMethods)
    if (k.m == m) return k.id;
  return "?";
}

void configureMethod(RestirParams& p) {
  InitialSamplingParams& ini = p.initial;
  VisibilityReuseParams& vis = p.visibility;
  switch (p.method) {
    case Method::Restir:
      ini.enableInitialVisibility = false; vis.combine = VisibilityCombine::None; vis.traceFinalVisibility = true; break;
    case Method::Bitterli2020:
      ini.enableInitialVisibility = true; ini.discardInvisibleInitial = true;
      vis.combine = VisibilityCombine::None; vis.traceFinalVisibility = true; break;
    case Method::Wyman2021:
      ini.enableInitialVisibility = true; vis.combine = VisibilityCombine::SelectedCandidate;
      vis.traceFinalVisibility = false; break;
    case Method::Tokuyoshi2024:
      ini.enableInitialVisibility = true; vis.combine = VisibilityCombine::WeightedAverage;
      vis.traceFinalVisibility = false; break;
    case Method::Tokuyoshi2024Bitterli:
      ini.enableInitialVisibility = true; ini.discardInvisibleInitial = true;
      vis.combine = VisibilityCombine::WeightedAverage; vis.traceFinalVisibility = false; break;
    case Method::Tokuyoshi2024Rgb:
      ini.enableInitialVisibility = true; vis.combine = VisibilityCombine::WeightedAverage;
      vis.carryRgb = true; vis.traceFinalVisibility = false; break;
    case Method::Reference:
      break;
  }
}

void applySetting(RestirParams& p, const std::string& key, const std::string& value) {
  if (key == "m_init") {
    p.initial.numInitialSamples = integer(key, value, 1);
    if (p.initial.numInitialSamples > 256) bad(key, value, "an integer in [1, 256]");
  }
  else if (key == "m_cap") p.temporal.maxHistoryLength = float(integer(key, value, 1));
  else if (key == "spatial_k") {
    p.spatial.numSpatialSamples = integer(key, value, 0);
    if (p.spatial.numSpatialSamples > 16) bad(key, value, "an integer in [0, 16]");
  }
  else if (key == "spatial_radius") {
    double v = number(key, value);
    if (!(v > 0)) bad(key, value, "a radius > 0 (px)");
    p.spatial.samplingRadius = float(v);
  } else if (key == "mis") {
    if (value == "balance") p.mis = MisMode::Balance;
    else if (value == "pairwise") p.mis = MisMode::Pairwise;
    else if (value == "1/M") p.mis = MisMode::OneOverM;
    else bad(key, value, "balance, pairwise or 1/M");
  } else if (key == "rays") {
    if (value == "spatial") p.visibility.schedule = RaySchedule::Spatial;
    else if (value == "fraction") p.visibility.schedule = RaySchedule::Fraction;
    else if (value == "age") p.visibility.schedule = RaySchedule::Age;
    else bad(key, value, "spatial, fraction or age");
  } else if (key == "spatial_fraction") {
    double v = number(key, value);
    if (v < 0 || v > 1) bad(key, value, "a number in [0, 1]");
    p.visibility.spatialFraction = float(v);
  } else if (key == "max_age") p.visibility.maxAge = integer(key, value, 1);
  else if (key == "max_distance") {
    double v = number(key, value);
    if (!(v > 0)) bad(key, value, "a distance > 0 (px)");
    p.visibility.maxDistance = float(v);
  } else if (key == "temporal") p.temporal.enableTemporal = integer(key, value, 0) != 0;
  else if (key == "normal_threshold") {
    double v = number(key, value);
    if (v < -1 || v > 1) bad(key, value, "a cosine in [-1, 1]");
    p.temporal.normalThreshold = p.spatial.normalThreshold = float(v);
  } else if (key == "depth_threshold") {
    double v = number(key, value);
    if (!(v > 0)) bad(key, value, "a relative depth > 0");
    p.temporal.depthThreshold = p.spatial.depthThreshold = float(v);
  } else if (key == "target") {
    if (value != "luminance") bad(key, value, "luminance (per-channel targets are not implemented yet)");
  } else {
    throw std::invalid_argument("unknown parameter '" + key + "'");
  }
}

}  // namespace vr
