// The per-pixel reservoir of docs/spec.md (renderers/embree/src/reservoir.h), packed in 4 vec4:
// (emitter bits, u, v, W), (M, vbar, age bits, originX), (C.rgb, originY), (pHatHere, -, -, -).
#ifndef VR_RESERVOIR_GLSL
#define VR_RESERVOIR_GLSL

struct Reservoir {
  LightSample y;
  float W, M, vbar;
  vec3 C;
  int age;
  float originX, originY;
  // p_hat(y) at the pixel and frame whose pass produced this reservoir, where that pass evaluated
  // it (initial RIS, a combination); -1 = not known. A cache, as Embree's Reservoir::pHatHere:
  // the value evaluateEmitter gives there, so using it for a candidate's target in its own domain
  // (P_[i][i]) changes no bit and saves that evaluation (the record's gathers and the geometry).
  float pHatHere;
};

Reservoir emptyReservoir() {
  Reservoir r;
  r.y = emptySample();
  r.W = 0.0; r.M = 0.0; r.vbar = 0.0; r.C = vec3(0.0); r.age = 0; r.originX = -1.0; r.originY = -1.0;
  r.pHatHere = -1.0;
  return r;
}

bool reservoirEmpty(Reservoir r) { return sampleEmpty(r.y) || !(r.W > 0.0); }
void clearSample(inout Reservoir r) { r.y = emptySample(); r.W = 0.0; r.vbar = 0.0; r.C = vec3(0.0); r.pHatHere = -1.0; }
bool finiteF(float x) { return !isinf(x) && !isnan(x); }
// RTXDI drops reservoirs whose weight is NaN/Inf when it loads them.
bool reservoirFinite(Reservoir r) {
  return finiteF(r.W) && finiteF(r.M) && finiteF(r.vbar) && finiteF(r.C.x + r.C.y + r.C.z);
}

Reservoir unpackReservoir(vec4 a, vec4 b, vec4 c, vec4 d) {
  Reservoir r;
  r.pHatHere = d.x;
  r.y.emitter = floatBitsToInt(a.x); r.y.u = a.y; r.y.v = a.z; r.W = a.w;
  r.M = b.x; r.vbar = b.y; r.age = floatBitsToInt(b.z); r.originX = b.w;
  r.C = c.xyz; r.originY = c.w;
  return r;
}
#define LOAD_RESERVOIR(buf, i) \
  unpackReservoir(buf[RESERVOIR_VEC4S * (i)], buf[RESERVOIR_VEC4S * (i) + 1], buf[RESERVOIR_VEC4S * (i) + 2], \
                  buf[RESERVOIR_VEC4S * (i) + 3])
#define STORE_RESERVOIR(buf, i, r) \
  buf[RESERVOIR_VEC4S * (i)] = vec4(intBitsToFloat((r).y.emitter), (r).y.u, (r).y.v, (r).W); \
  buf[RESERVOIR_VEC4S * (i) + 1] = vec4((r).M, (r).vbar, intBitsToFloat((r).age), (r).originX); \
  buf[RESERVOIR_VEC4S * (i) + 2] = vec4((r).C, (r).originY); \
  buf[RESERVOIR_VEC4S * (i) + 3] = vec4((r).pHatHere, 0.0, 0.0, 0.0)

#endif
