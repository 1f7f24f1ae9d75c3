// tests/vectors/emitters.json (a file of "kind": "emitters") through native_common/emitters.cpp:
// shaping factors, dome samples and dome background lookups, one JSON result per case.
#pragma once
#include <nlohmann/json.hpp>

namespace vr {
nlohmann::json emitterVectorResults(const nlohmann::json& doc);
}
