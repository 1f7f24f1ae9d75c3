// The method and its parameters, one struct per concern, named for what each field switches
// (RTXDI's style). The Python side validates the same keys (renderers/params.py).
#pragma once
#include <string>

namespace vr {

enum class Method { Restir, Bitterli2020, Wyman2021, Tokuyoshi2024, Tokuyoshi2024Bitterli, Tokuyoshi2024Rgb, Reference };
enum class MisMode { Balance, Pairwise, OneOverM };
enum class RaySchedule { Spatial, Fraction, Age };
// How the shading visibility is formed from the candidates of a resampling step.
enum class VisibilityCombine { None, SelectedCandidate, WeightedAverage };

struct InitialSamplingParams {
  int numInitialSamples = 8;              // m_init
  bool enableInitialVisibility = false;   // trace V(x_q, y0)
  bool discardInvisibleInitial = false;   // Bitterli 2020: zero W0 when occluded
};
struct TemporalParams {
  bool enableTemporal = true;
  float maxHistoryLength = 20;            // m_cap, in units of the canonical M (= 1)
  float normalThreshold = 0.5f;
  float depthThreshold = 0.1f;
};
struct SpatialParams {
  int numSpatialSamples = 1;              // spatial_k
  float samplingRadius = 32.0f;           // px
  float normalThreshold = 0.5f;
  float depthThreshold = 0.1f;
};
struct VisibilityReuseParams {
  VisibilityCombine combine = VisibilityCombine::None;
  bool carryRgb = false;                  // tokuyoshi2024-rgb: RGB estimate C instead of Vbar
  bool traceFinalVisibility = true;       // restir, bitterli2020: V(x_q, X) at shading
  RaySchedule schedule = RaySchedule::Spatial;
  float spatialFraction = 1.0f;           // schedule "fraction": share of pixels that trace
  int maxAge = 4;                         // schedule "age": RTXDI's reuse rule
  float maxDistance = 16.0f;              // px
};

struct RestirParams {
  Method method = Method::Restir;
  MisMode mis = MisMode::Balance;
  InitialSamplingParams initial;
  TemporalParams temporal;
  SpatialParams spatial;
  VisibilityReuseParams visibility;
};

// Parses a METHODS.md method id; false if unknown.
bool parseMethod(const std::string& id, Method& out);
const char* methodId(Method m);
// Applies the method's visibility switches (the table of METHODS.md).
void configureMethod(RestirParams& p);
// key=value from --set; throws std::invalid_argument naming the key on a bad key or value.
void applySetting(RestirParams& p, const std::string& key, const std::string& value);

}  // namespace vr
