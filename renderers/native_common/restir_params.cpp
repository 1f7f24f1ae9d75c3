#include "restir_params.h"

#include <cmath>
#include <functional>
#include <map>
#include <stdexcept>

#include "method_table.h"

namespace vr {
namespace {

using json = nlohmann::json;

const json& table() {
  static const json t = json::parse(kMethodTableJson);
  return t;
}

const json* findRow(const char* section, const char* field, const std::string& value) {
  for (const json& row : table().at(section))
    if (row.at(field).get<std::string>() == value) return &row;
  return nullptr;
}

[[noreturn]] void bad(const std::string& key, const std::string& value, const json& row) {
  throw std::invalid_argument("parameter " + key + "=" + value + ": expected " +
                              row.at("what").get<std::string>());
}

// The value of `text` for parameter `row`, checked against its type and bounds.
json parseValue(const json& row, const std::string& key, const std::string& text) {
  const std::string type = row.at("type");
  if (type == "enum") {
    for (const json& v : row.at("values"))
      if (v.get<std::string>() == text) return text;
    bad(key, text, row);
  }
  double v = 0;
  try {
    size_t used = 0;
    v = std::stod(text, &used);
    if (used != text.size()) bad(key, text, row);
  } catch (const std::logic_error&) {
    bad(key, text, row);
  }
  if (!std::isfinite(v) || (type == "int" && v != std::floor(v))) bad(key, text, row);
  if (row.contains("min")) {
    double lo = row.at("min");
    bool exclusive = row.value("min_exclusive", false);
    if (exclusive ? !(v > lo) : !(v >= lo)) bad(key, text, row);
  }
  if (row.contains("max") && !(v <= row.at("max").get<double>())) bad(key, text, row);
  return type == "int" ? json(int(v)) : json(v);
}

// Where each parameter of the table lands in RestirParams: the one place a key meets a field.
using Setter = std::function<void(RestirParams&, const json&)>;
const std::map<std::string, Setter>& setters() {
  static const std::map<std::string, Setter> s = {
      {"m_init", [](RestirParams& p, const json& v) { p.initial.numInitialSamples = v; }},
      {"m_cap", [](RestirParams& p, const json& v) { p.temporal.maxHistoryLength = v.get<float>(); }},
      {"spatial_k", [](RestirParams& p, const json& v) { p.spatial.numSpatialSamples = v; }},
      {"spatial_radius", [](RestirParams& p, const json& v) { p.spatial.samplingRadius = v; }},
      {"mis", [](RestirParams& p, const json& v) {
         p.mis = v == "balance" ? MisMode::Balance : v == "pairwise" ? MisMode::Pairwise : MisMode::OneOverM;
       }},
      {"rays", [](RestirParams& p, const json& v) {
         p.visibility.schedule = v == "spatial" ? RaySchedule::Spatial
                                 : v == "fraction" ? RaySchedule::Fraction : RaySchedule::Age;
       }},
      {"spatial_fraction", [](RestirParams& p, const json& v) { p.visibility.spatialFraction = v; }},
      {"max_age", [](RestirParams& p, const json& v) { p.visibility.maxAge = v; }},
      {"max_distance", [](RestirParams& p, const json& v) { p.visibility.maxDistance = v; }},
      {"temporal", [](RestirParams& p, const json& v) { p.temporal.enableTemporal = v.get<int>() != 0; }},
      {"normal_threshold", [](RestirParams& p, const json& v) {
         p.temporal.normalThreshold = p.spatial.normalThreshold = v;
       }},
      {"depth_threshold", [](RestirParams& p, const json& v) {
         p.temporal.depthThreshold = p.spatial.depthThreshold = v;
       }},
      {"target", [](RestirParams&, const json&) {}},   // luminance is the only target
  };
  return s;
}

void applyValue(RestirParams& p, const std::string& key, const json& value) {
  auto it = setters().find(key);
  if (it == setters().end())
    throw std::logic_error("method table parameter '" + key + "' has no field in RestirParams");
  it->second(p, value);
}

}  // namespace

bool configureMethod(const std::string& id, RestirParams& p) {
  const json* row = findRow("methods", "id", id);
  if (!row) return false;
  p = RestirParams{};
  p.method = id;
  p.reference = row->at("reference");
  p.initial.enableInitialVisibility = row->at("initial_visibility");
  p.initial.discardInvisibleInitial = row->at("discard_invisible_initial");
  const std::string combine = row->at("combine");
  p.visibility.combine = combine == "selected" ? VisibilityCombine::SelectedCandidate
                         : combine == "wis"    ? VisibilityCombine::WeightedAverage
                                               : VisibilityCombine::None;
  p.visibility.carryRgb = row->at("carry_rgb");
  p.visibility.traceFinalVisibility = row->at("trace_final_visibility");
  for (const json& param : table().at("parameters")) applyValue(p, param.at("key"), param.at("default"));
  return true;
}

void applySetting(RestirParams& p, const std::string& key, const std::string& value) {
  const json* row = findRow("parameters", "key", key);
  if (!row) throw std::invalid_argument("unknown parameter '" + key + "'");
  applyValue(p, key, parseValue(*row, key, value));
}

json describeParams(const RestirParams& p) {
  static const char* kCombine[] = {"none", "selected", "wis"};
  static const char* kMis[] = {"balance", "pairwise", "1/M"};
  static const char* kRays[] = {"spatial", "fraction", "age"};
  return {{"switches", {{"initial_visibility", p.initial.enableInitialVisibility},
                        {"discard_invisible_initial", p.initial.discardInvisibleInitial},
                        {"combine", kCombine[int(p.visibility.combine)]},
                        {"carry_rgb", p.visibility.carryRgb},
                        {"trace_final_visibility", p.visibility.traceFinalVisibility},
                        {"reference", p.reference}}},
          {"parameters", {{"m_init", p.initial.numInitialSamples},
                          {"m_cap", int(p.temporal.maxHistoryLength)},
                          {"spatial_k", p.spatial.numSpatialSamples},
                          {"spatial_radius", p.spatial.samplingRadius},
                          {"mis", kMis[int(p.mis)]},
                          {"rays", kRays[int(p.visibility.schedule)]},
                          {"spatial_fraction", p.visibility.spatialFraction},
                          {"max_age", p.visibility.maxAge},
                          {"max_distance", p.visibility.maxDistance},
                          {"temporal", p.temporal.enableTemporal ? 1 : 0},
                          {"normal_threshold", p.spatial.normalThreshold},
                          {"depth_threshold", p.spatial.depthThreshold},
                          {"target", "luminance"}}}};
}

}  // namespace vr
