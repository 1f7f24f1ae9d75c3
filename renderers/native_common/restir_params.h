// The method and its parameters, one struct per concern, named for what each field switches
// (RTXDI's style). Which method sets which switch, and every parameter's default and bounds,
// come from the method table (core/method_table.json, compiled in): no method is named
// in C++ code.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

namespace vr {

enum class MisMode { Balance, Pairwise, OneOverM };
enum class RaySchedule { Spatial, Fraction, Age };
// How the shading visibility is formed from the candidates of a resampling step.
enum class VisibilityCombine { None, SelectedCandidate, WeightedAverage };

struct InitialSamplingParams {
  int numInitialSamples = 0;              // m_init
  bool enableInitialVisibility = false;   // trace V(x_q, y0)
  bool discardInvisibleInitial = false;   // Bitterli 2020: zero W0 when occluded
};
struct TemporalParams {
  bool enableTemporal = false;
  float maxHistoryLength = 0;             // m_cap, in units of the canonical M (= 1)
  float normalThreshold = 0;
  float depthThreshold = 0;
};
struct SpatialParams {
  int numSpatialSamples = 0;              // spatial_k
  float samplingRadius = 0;               // px
  float normalThreshold = 0;
  float depthThreshold = 0;
};
struct VisibilityReuseParams {
  VisibilityCombine combine = VisibilityCombine::None;
  bool carryRgb = false;                  // tokuyoshi2024-rgb: RGB estimate C instead of Vbar
  bool traceFinalVisibility = true;       // restir, bitterli2020: V(x_q, X) at shading
  RaySchedule schedule = RaySchedule::Spatial;
  float spatialFraction = 0;              // schedule "fraction": share of pixels that trace
  int maxAge = 0;                         // schedule "age": RTXDI's reuse rule
  float maxDistance = 0;                  // px
};

struct RestirParams {
  std::string method;                     // the method table's id
  bool reference = false;                 // the converged reference: no reuse
  MisMode mis = MisMode::Balance;
  InitialSamplingParams initial;
  TemporalParams temporal;
  SpatialParams spatial;
  VisibilityReuseParams visibility;
};

// The method's switches from the table and every parameter at its default; false if the id is
// not a method of the table.
bool configureMethod(const std::string& id, RestirParams& p);
// key=value from --set, checked against the table's bounds; throws std::invalid_argument
// naming the key on a bad key or value.
void applySetting(RestirParams& p, const std::string& key, const std::string& value);
// Every switch and parameter as the binary will use them (render.json's "resolved").
nlohmann::json describeParams(const RestirParams& p);

}  // namespace vr
