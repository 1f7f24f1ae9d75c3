#include "gpu_readback.h"

namespace vr {

FrameImage readFrameImage(const GpuResources& R, const SequenceShape& shape) {
  const size_t N = shape.pixels;
  constexpr size_t texel = 4 * OUTPUT_TEXEL_VEC4S;
  FrameImage img;
  img.width = shape.width;
  img.height = shape.height;
  img.rgb.resize(3 * N);
  img.vbar.resize(N);
  img.weight.resize(N);
  img.confidence.resize(N);
  const float* color = static_cast<const float*>(R.readColor.mapped);
  const float* aux = static_cast<const float*>(R.readAux.mapped);   // vbar, W, M
  for (size_t i = 0; i < N; ++i) {
    for (int c = 0; c < 3; ++c) img.rgb[3 * i + c] = color[texel * i + c];
    img.vbar[i] = aux[texel * i];
    img.weight[i] = aux[texel * i + 1];
    img.confidence[i] = aux[texel * i + 2];
  }
  // The primary hit's albedo (texel vec4 2) and normal (vec4 1), 0 on a miss (vec4 0's w == 0):
  // shaders/gbuffer.comp, as Embree's writeAuxImages.
  img.albedo.assign(3 * N, 0.0f);
  img.normal.assign(3 * N, 0.0f);
  const float* g = static_cast<const float*>(R.readGbuf.mapped);
  constexpr size_t gtexel = 4 * GBUFFER_TEXEL_VEC4S;
  for (size_t i = 0; i < N; ++i) {
    const float* t = g + gtexel * i;
    if (t[3] == 0.0f) continue;
    for (int c = 0; c < 3; ++c) {
      img.normal[3 * i + c] = t[4 + c];
      img.albedo[3 * i + c] = t[8 + c];
    }
  }
  if (shape.reference) {
    img.variance.resize(3 * N);
    const float* var = static_cast<const float*>(R.readVariance.mapped);
    for (size_t i = 0; i < N; ++i)
      for (int c = 0; c < 3; ++c) img.variance[3 * i + c] = var[texel * i + c];
  }
  return img;
}

uint32_t readCounter(const GpuResources& R, uint32_t slot) {
  return static_cast<const uint32_t*>(R.readCounters.mapped)[slot];
}

void readRayCounts(const GpuResources& R, const SequenceShape& shape, GpuFrameStats& stats) {
  if (shape.reference) {
    stats.rays.emplace_back("reference", readCounter(R, COUNTER_REFERENCE));
  } else {
    stats.rays.emplace_back("initial", readCounter(R, COUNTER_INITIAL));
    stats.rays.emplace_back("spatial", readCounter(R, COUNTER_SPATIAL));
    stats.rays.emplace_back("final", readCounter(R, COUNTER_FINAL));
  }
}

void appendVpls(const GpuResources& R, const SequenceShape& shape, std::vector<Emitter>& list,
                std::vector<float>& records) {
  const float* out = static_cast<const float*>(R.readVpl.mapped);
  for (int i = 0; i < shape.vplPaths; ++i) {
    const float* o = out + size_t(i) * kVplOutFloats;
    if (o[kEmitterFloats] > 0.5f) {   // the 'made' flag after the record
      list.push_back(Emitter::fromRecord(o));
      records.insert(records.end(), o, o + kEmitterFloats);
    }
  }
}

}  // namespace vr
