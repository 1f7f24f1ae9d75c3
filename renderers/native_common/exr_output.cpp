#include "exr_output.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>

namespace vr {

void writeFrameExr(const std::string& path, const FrameImage& img,
                   const std::vector<std::pair<std::string, std::string>>& attributes) {
  Imf::Header header(img.width, img.height);
  // Uncompressed: the frames' float noise hardly compresses (RLE: a 320x180 method frame 5%
  // smaller, ZIP 20%), while every frame is written once and read back at least once (the job's
  // recording hashes its pixels): none writes ~1.5x and reads ~3x faster than RLE, which wrote
  // 3x faster than ZIP (bench/README.md, "EXR frames" and session 8). core/exr.py writes the same.
  header.compression() = Imf::NO_COMPRESSION;
  for (auto& kv : attributes) header.insert(kv.first, Imf::StringAttribute(kv.second));
  Imf::FrameBuffer fb;
  const size_t px = sizeof(float), row = sizeof(float) * img.width;
  const char* names[3] = {"R", "G", "B"};
  for (int c = 0; c < 3; ++c) {
    header.channels().insert(names[c], Imf::Channel(Imf::FLOAT));
    fb.insert(names[c], Imf::Slice(Imf::FLOAT, (char*)(img.rgb.data() + c), 3 * px, 3 * row));
  }
  auto single = [&](const char* name, const std::vector<float>& v) {
    header.channels().insert(name, Imf::Channel(Imf::FLOAT));
    fb.insert(name, Imf::Slice(Imf::FLOAT, (char*)v.data(), px, row));
  };
  single("aux.vbar", img.vbar);
  single("aux.W", img.weight);
  single("aux.M", img.confidence);
  auto triple = [&](const char* const names3[3], const std::vector<float>& v) {
    for (int c = 0; c < 3; ++c) {
      header.channels().insert(names3[c], Imf::Channel(Imf::FLOAT));
      fb.insert(names3[c], Imf::Slice(Imf::FLOAT, (char*)(v.data() + c), 3 * px, 3 * row));
    }
  };
  const char* const albedoNames[3] = {"aux.albedo.R", "aux.albedo.G", "aux.albedo.B"};
  const char* const normalNames[3] = {"aux.normal.X", "aux.normal.Y", "aux.normal.Z"};
  if (!img.albedo.empty()) triple(albedoNames, img.albedo);
  if (!img.normal.empty()) triple(normalNames, img.normal);
  if (!img.variance.empty()) {
    const char* vnames[3] = {"var.R", "var.G", "var.B"};
    for (int c = 0; c < 3; ++c) {
      header.channels().insert(vnames[c], Imf::Channel(Imf::FLOAT));
      fb.insert(vnames[c], Imf::Slice(Imf::FLOAT, (char*)(img.variance.data() + c), 3 * px, 3 * row));
    }
  }
  Imf::OutputFile file(path.c_str(), header);
  file.setFrameBuffer(fb);
  file.writePixels(img.height);
}

}  // namespace vr
