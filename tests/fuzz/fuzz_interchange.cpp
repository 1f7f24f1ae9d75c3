// libFuzzer harness of the native interchange reader (renderers/native_common/scene_io.cpp).
// Input: a 4-byte little-endian header length, the scene.json text, then the scene.bin bytes.
// Every input must end in a parsed scene or an InterchangeError: anything else is a bug.
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "scene_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 4) return 0;
  uint32_t n;
  std::memcpy(&n, data, 4);
  if (n > size - 4) n = uint32_t(size - 4);
  std::string header(reinterpret_cast<const char*>(data + 4), n);
  std::vector<char> blob(reinterpret_cast<const char*>(data + 4 + n), reinterpret_cast<const char*>(data + size));
  try {
    vr::parseScene(header, std::move(blob), "fuzz");
  } catch (const vr::InterchangeError&) {
  }
  return 0;
}
