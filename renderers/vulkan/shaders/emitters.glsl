// Emitters of one frame, statement for statement renderers/native_common/emitters.cpp: the
// records of docs/interchange.md (32 floats = 8 vec4), the alias-table pick, the point on the
// emitter, the source pdf and the unshadowed contribution f_q(y) with p_hat = luminance(f).
#ifndef VR_EMITTERS_GLSL
#define VR_EMITTERS_GLSL

// A dome texel's vec4 k (2 per texel): the Environment buffer; tests/vectors/emitters.json runs
// through vectors.comp with the table in its input buffer instead.
#ifndef ENV_TEXEL
#define ENV_TEXEL(k) envTexels[k]
#endif

#include "albedo.glsl"   // textured emitter triangles look their radiance up as the albedo does
// The mesh count before the textures in the albedo data (vectors.comp packs textures alone).
#ifndef EMISSION_MESH_COUNT
#define EMISSION_MESH_COUNT F.meshCount
#endif

const int EMITTER_RECT = 0, EMITTER_DISK = 1, EMITTER_SPHERE = 2, EMITTER_DISTANT = 3,
          EMITTER_POINT = 4, EMITTER_TRIANGLE = 5, EMITTER_VPL = 6, EMITTER_DOME = 7;

struct Emitter {
  int type;
  vec3 p, a, b, n, radiance;
  float param, measure, power, source;
  vec3 axis, focusTint;               // UsdLux.ShapingAPI (core/emitter_shaping.py)
  float coneCutoff, coneSmoothStart, focus;
  bool shaped;
  vec2 uv0, uv1, uv2;   // a textured emitter triangle (slots 20-25): the corners' uvs
  int texture;          // slot 30
  bool textured;        // slot 31
  int linkGroup;        // slot 30 of a UsdLux light: its light-link group (core/light_links.py), 0 = all
};

Emitter unpackEmitter(vec4 r0, vec4 r1, vec4 r2, vec4 r3, vec4 r4, vec4 r5, vec4 r6, vec4 r7) {
  Emitter e;
  e.type = int(r0.x);
  e.p = r0.yzw;
  e.a = r1.xyz;
  e.b = vec3(r1.w, r2.x, r2.y);
  e.n = vec3(r2.z, r2.w, r3.x);
  e.radiance = r3.yzw;
  e.param = r4.x; e.measure = r4.y; e.power = r4.z; e.source = r4.w;
  e.axis = r5.xyz; e.coneCutoff = r5.w; e.coneSmoothStart = r6.x; e.focus = r6.y;
  e.focusTint = vec3(r6.zw, r7.x); e.shaped = r7.y != 0.0;
  e.uv0 = r5.xy; e.uv1 = r5.zw; e.uv2 = r6.xy;
  e.texture = int(r7.z);
  e.textured = e.type == EMITTER_TRIANGLE && r7.w != 0.0;
  e.linkGroup = e.type == EMITTER_TRIANGLE || e.type == EMITTER_VPL ? 0 : int(r7.z);
  return e;
}

#define EMITTER_VEC4(prev, k) ((prev) ? prevEmitterData[k] : emitterData[k])

// prev: the previous frame's records (temporal reuse evaluates p_hat there). The vec4s r5, r6
// (shaping fields of a light, corner uvs of a textured triangle) are read only for a shaped
// emitter or a textured triangle: nothing reads them otherwise (shapingFactor returns 1 first),
// and on lavapipe each vec4 of a record indexed by a candidate is a gather, a scalar load a lane.
Emitter loadEmitter(int i, bool prev) {
  int k = EMITTER_VEC4S * i;
  vec4 r5 = vec4(0.0), r6 = vec4(0.0), r7 = EMITTER_VEC4(prev, k + 7);
  if (r7.y != 0.0 || r7.w != 0.0) {   // shaped (29), or a textured triangle (31): its uvs
    r5 = EMITTER_VEC4(prev, k + 5);
    r6 = EMITTER_VEC4(prev, k + 6);
  }
  return unpackEmitter(EMITTER_VEC4(prev, k), EMITTER_VEC4(prev, k + 1), EMITTER_VEC4(prev, k + 2),
                       EMITTER_VEC4(prev, k + 3), EMITTER_VEC4(prev, k + 4), r5, r6, r7);
}

// The ShapingAPI factor of e for a unit emission direction (light -> receiver): emitters.cpp's.
vec3 shapingFactor(Emitter e, vec3 emitDir) {
  if (!e.shaped) return vec3(1.0);
  float cosT = clamp(dot(e.axis, emitDir), -1.0, 1.0);
  float theta = acos(cosT);
  if (theta > e.coneCutoff) return vec3(0.0);
  float cone = 1.0;
  if (e.coneSmoothStart < e.coneCutoff) {
    float t = clamp((theta - e.coneSmoothStart) / (e.coneCutoff - e.coneSmoothStart), 0.0, 1.0);
    cone = 1.0 - t * t * (3.0 - 2.0 * t);
  }
  float falloff = e.focus > 0.0 ? pow(abs(cosT), e.focus) : 1.0;
  return (e.focusTint + (vec3(1.0) - e.focusTint) * falloff) * cone;
}

// A dome's direction from (u, v) through its texel alias table (core/environment.py), the
// texel's radiance times the record's, and the direction's solid-angle pdf: emitters.cpp's.
void domeDirection(Emitter e, float u, float v, out vec3 dir, out vec3 radiance, out float pdf) {
  int off = int(e.p.x), W = int(e.p.y), H = int(e.p.z);
  vec3 l;
  if (W == 0) {
    float z = 1.0 - 2.0 * u, r = sqrt(max(0.0, 1.0 - z * z)), phi = 2.0 * float(PI) * v;
    l = vec3(r * cos(phi), r * sin(phi), z);
    pdf = 1.0 / (4.0 * float(PI));
    radiance = e.radiance;
  } else {
    int n = W * H;
    float scaled = u * float(n);
    int i = min(int(scaled), n - 1);
    float frac = scaled - float(i);
    vec4 t1 = ENV_TEXEL(ENV_TEXEL_VEC4S * (off + i) + 1);
    int texel = i;
    float s;
    if (frac < t1.x) s = frac / t1.x;
    else { texel = int(t1.y); s = (frac - t1.x) / (1.0 - t1.x); }
    s = min(s, 0.99999994);
    vec4 t0 = ENV_TEXEL(ENV_TEXEL_VEC4S * (off + texel));
    int row = texel / W, col = texel - row * W;
    float x = (float(col) + s) / float(W);
    float c0 = cos(float(PI) * float(row) / float(H)), c1 = cos(float(PI) * float(row + 1) / float(H));
    float cosT = c0 + v * (c1 - c0), sinT = sqrt(max(0.0, 1.0 - cosT * cosT));
    float lon = float(PI) * (1.0 - 2.0 * x);
    l = vec3(sinT * sin(lon), cosT, sinT * cos(lon));
    pdf = t0.w;
    radiance = e.radiance * t0.xyz;
  }
  dir = safeNormalize(e.a * l.x + e.b * l.y + e.n * l.z);
}

vec3 domeRadiance(Emitter e, vec3 d) {
  int off = int(e.p.x), W = int(e.p.y), H = int(e.p.z);
  if (W == 0) return e.radiance;
  vec3 l = vec3(dot(d, e.a), dot(d, e.b), dot(d, e.n));
  float x = 0.5 - atan(l.x, l.z) / (2.0 * float(PI));
  int col = clamp(int(x * float(W)), 0, W - 1);
  float theta = acos(clamp(l.y, -1.0, 1.0));
  int row = clamp(int(theta / float(PI) * float(H)), 0, H - 1);
  return e.radiance * ENV_TEXEL(ENV_TEXEL_VEC4S * (off + row * W + col)).xyz;
}

// What a camera ray leaving the scene along d sees: the sum of the domes (EmitterSet::background).
vec3 background(vec3 d) {
  vec3 sum = vec3(0.0);
  for (int i = 0; i < F.emitterCount; ++i) {   // dome records come first (core/emitters.py)
    if (int(emitterData[EMITTER_VEC4S * i].x) != EMITTER_DOME) break;
    sum += domeRadiance(loadEmitter(i, false), d);
  }
  return sum;
}

struct LightSample { int emitter; float u, v; };
LightSample emptySample() { LightSample y; y.emitter = -1; y.u = 0.0; y.v = 0.0; return y; }
bool sampleEmpty(LightSample y) { return y.emitter < 0; }

struct LightContribution {
  vec3 f;            // rho/pi * Le * G
  float pHat;        // luminance(f)
  vec3 toLight;
  float distance;    // INF for distant lights
};

void concentricDisk(float u, float v, out float dx, out float dy) {
  float a = 2.0 * u - 1.0, b = 2.0 * v - 1.0;
  if (a == 0.0 && b == 0.0) { dx = 0.0; dy = 0.0; return; }
  float r, phi;
  if (abs(a) > abs(b)) { r = a; phi = (float(PI) / 4.0) * (b / a); }
  else { r = b; phi = float(PI) / 2.0 - (float(PI) / 4.0) * (a / b); }
  dx = r * cos(phi);
  dy = r * sin(phi);
}

void orthonormalBasis(vec3 n, out vec3 t, out vec3 b) {
  float sgn = (floatBitsToUint(n.z) & 0x80000000u) != 0u ? -1.0 : 1.0;   // std::copysign(1, n.z)
  float a = -1.0 / (sgn + n.z), c = n.x * n.y * a;
  t = vec3(1.0 + sgn * n.x * n.x * a, sgn * c, -sgn * n.x);
  b = vec3(c, sgn + n.y * n.y * a, -n.y);
}

vec3 sampleCone(vec3 axis, float cosMax, float u, float v) {
  float cosT = 1.0 - u * (1.0 - cosMax), sinT = sqrt(max(0.0, 1.0 - cosT * cosT));
  float phi = 2.0 * float(PI) * v;
  vec3 t, b;
  orthonormalBasis(axis, t, b);
  return safeNormalize(t * (sinT * cos(phi)) + b * (sinT * sin(phi)) + axis * cosT);
}

// Alias-table pick from u0 (Vose's table, built on the host by EmitterSet), point from (u1, u2).
LightSample sampleEmitters(float u0, float u1, float u2) {
  LightSample y = emptySample();
  if (F.emitterCount == 0 || F.totalPower <= 0.0) return y;
  float scaled = u0 * float(F.emitterCount);
  int i = min(int(scaled), F.emitterCount - 1);
  float frac = scaled - float(i);
  vec2 entry = aliasTable[i];
  y.emitter = frac < entry.x ? i : floatBitsToInt(entry.y);
  y.u = u1;
  y.v = u2;
  return y;
}

// The source pdf of y on emitter record e (y.emitter's, loaded by the caller: a candidate loads
// its record once for the pdf and the target; on lavapipe each of the record's 8 vec4 loads is a
// gather of one scalar load a lane).
float sourcePdfOf(Emitter e, LightSample y) {
  if (F.totalPower <= 0.0) return 0.0;
  float pick = max(0.0, e.power) / F.totalPower;
  if (e.type == EMITTER_RECT || e.type == EMITTER_DISK || e.type == EMITTER_SPHERE || e.type == EMITTER_TRIANGLE)
    return e.measure > 0.0 ? pick / e.measure : 0.0;
  if (e.type == EMITTER_DISTANT) return e.measure > 0.0 ? pick / e.measure : pick;
  if (e.type == EMITTER_DOME) {
    vec3 dir, radiance;
    float pdf;
    domeDirection(e, y.u, y.v, dir, radiance, pdf);
    return pick * pdf;
  }
  return pick;   // point, VPL: a delta position
}

float sourcePdf(LightSample y) {
  if (sampleEmpty(y) || F.totalPower <= 0.0) return 0.0;
  return sourcePdfOf(loadEmitter(y.emitter, false), y);
}

// The cone sphere light e subtends at x (emitters.cpp sphereCone): the unit axis from the centre
// towards x, sin^2 and 1 - cos of its half-angle; false inside or on the sphere or at radius 0.
bool sphereCone(Emitter e, vec3 x, out vec3 axis, out float sin2Max, out float oneMinusCosMax) {
  vec3 w = x - e.p;
  float dc2 = dot(w, w), r2 = e.param * e.param;
  axis = vec3(0.0); sin2Max = 0.0; oneMinusCosMax = 0.0;
  if (!(e.param > 0.0) || !(dc2 > r2)) return false;
  sin2Max = r2 / dc2;
  oneMinusCosMax = sin2Max / (1.0 + sqrt(1.0 - sin2Max));   // no cancellation in a small cone
  axis = w * (1.0 / sqrt(dc2));
  return true;
}

// The sphere coordinates of the point (u1, u2) draw uniformly in the cone (sampleVisibleSphere).
vec2 sampleVisibleSphere(vec3 axis, float sin2Max, float oneMinusCosMax, float u1, float u2) {
  float t = u1 * oneMinusCosMax;   // 1 - cos(theta), theta from the cone's axis at x
  float sin2Theta = t * (2.0 - t), cosTheta = 1.0 - t;
  float cosAlpha = sin2Theta / sqrt(sin2Max) + cosTheta * sqrt(max(0.0, 1.0 - sin2Theta / sin2Max));
  float sinAlpha = sqrt(max(0.0, 1.0 - cosAlpha * cosAlpha));
  float phi = 2.0 * float(PI) * u2;
  vec3 t0, t1;
  orthonormalBasis(axis, t0, t1);
  vec3 n = axis * cosAlpha + (t0 * cos(phi) + t1 * sin(phi)) * sinAlpha;
  float v = atan(n.y, n.x) / (2.0 * float(PI));
  if (v < 0.0) v += 1.0;
  if (v >= 1.0) v = 0.0;
  return vec2(clamp(0.5 * (1.0 - n.z), 0.0, 1.0), v);
}

// A candidate at x: a sphere light's point drawn in the cone it subtends at x, its sphere
// coordinates in (u, v) (EmitterSet::sampleAt); y as sampleEmitters drew it otherwise.
LightSample sampleAtOf(Emitter e, vec3 x, LightSample y) {
  vec3 axis;
  float sin2Max, oneMinusCosMax;
  if (e.type == EMITTER_SPHERE && sphereCone(e, x, axis, sin2Max, oneMinusCosMax)) {
    vec2 uv = sampleVisibleSphere(axis, sin2Max, oneMinusCosMax, y.u, y.v);
    y.u = uv.x;
    y.v = uv.y;
  }
  return y;
}

vec3 pointOnEmitter(Emitter e, LightSample y) {
  if (e.type == EMITTER_RECT) return e.p + e.a * y.u + e.b * y.v;
  if (e.type == EMITTER_DISK) { float dx, dy; concentricDisk(y.u, y.v, dx, dy); return e.p + e.a * dx + e.b * dy; }
  if (e.type == EMITTER_SPHERE) {
    float z = 1.0 - 2.0 * y.u, r = sqrt(max(0.0, 1.0 - z * z)), phi = 2.0 * float(PI) * y.v;
    return e.p + vec3(r * cos(phi), r * sin(phi), z) * e.param;
  }
  if (e.type == EMITTER_TRIANGLE) {
    float su = sqrt(y.u);
    return e.p + e.a * (su * (1.0 - y.v)) + e.b * (su * y.v);
  }
  if (e.type == EMITTER_DISTANT) return e.measure > 0.0 ? sampleCone(e.p, e.param, y.u, y.v) : e.p;
  if (e.type == EMITTER_DOME) {
    vec3 dir, radiance;
    float pdf;
    domeDirection(e, y.u, y.v, dir, radiance, pdf);
    return dir;
  }
  return e.p;
}

// The pdf of point q on sphere light e drawn from x, area measure, no pick (spherePointPdf).
float spherePointPdf(Emitter e, vec3 x, vec3 q) {
  if (!(e.measure > 0.0)) return 0.0;
  vec3 axis;
  float sin2Max, oneMinusCosMax;
  if (!sphereCone(e, x, axis, sin2Max, oneMinusCosMax)) return 1.0 / e.measure;
  vec3 w = q - x;
  float d2 = dot(w, w);
  if (!(d2 > 0.0)) return 0.0;
  vec3 dir = w * (1.0 / sqrt(d2));
  float cosY = max(0.0, dot(safeNormalize(q - e.p), -dir));
  return cosY / (d2 * (2.0 * float(PI) * oneMinusCosMax));
}

// sampleAtOf's pdf of y at x (EmitterSet::sourcePdfAt): a sphere light's in its cone, any
// other emitter's sourcePdfOf.
float sourcePdfAtOf(Emitter e, vec3 x, LightSample y) {
  if (e.type != EMITTER_SPHERE || F.totalPower <= 0.0) return sourcePdfOf(e, y);
  return max(0.0, e.power) / F.totalPower * spherePointPdf(e, x, pointOnEmitter(e, y));
}

// The emitted radiance at y's point (pointOnEmitter's barycentrics): a textured triangle's
// texture lookup times the record's radiance (EmitterSet::radianceAt), else the radiance.
vec3 emitterRadianceAt(Emitter e, LightSample y) {
  if (!e.textured) return e.radiance;
  float su = sqrt(y.u), b1 = su * (1.0 - y.v), b2 = su * y.v, b0 = 1.0 - b1 - b2;
  vec2 uv = e.uv0 * b0 + e.uv1 * b1 + e.uv2 * b2;
  return e.radiance * textureLookup(e.texture, EMISSION_MESH_COUNT, uv.x, uv.y);
}

LightContribution noContribution() {
  LightContribution c;
  c.f = vec3(0.0); c.pHat = 0.0; c.toLight = vec3(0.0); c.distance = 0.0;
  return c;
}

// f_q(y) and p_hat_q(y) at surface s with the current (prev = false) or previous frame's emitters.
// The same on y.emitter's record e, loaded by the caller.
// Light linking: a linked light (group g) lights the meshes whose mask (the float bits of their
// record's emission.w, src/gpu_upload.cpp) has bit g - 1.
bool emitterLights(Emitter e, Surface s) {
  if (e.linkGroup == 0) return true;
  if (s.mesh < 0) return false;
  uint links = floatBitsToUint(meshData[MESH_VEC4S * s.mesh + 9].w);
  return ((links >> uint(e.linkGroup - 1)) & 1u) != 0u;
}

LightContribution evaluateEmitterOf(Surface s, Emitter e, LightSample y) {
  LightContribution c = noContribution();
  if (!s.valid || !emitterLights(e, s)) return c;
  vec3 brdf = s.albedo * (1.0 / float(PI));
  if (e.type == EMITTER_DOME) {   // a distant environment: unoccluded beyond the scene
    vec3 dir, radiance;
    float pdf;
    domeDirection(e, y.u, y.v, dir, radiance, pdf);
    float cosX = dot(s.normal, dir);
    if (cosX <= 0.0) return c;
    c.toLight = dir;
    c.distance = INF;
    c.f = brdf * radiance * cosX;
    c.pHat = luminance(c.f);
    if (!(c.pHat > 0.0) || isinf(c.pHat) || isnan(c.pHat)) { c.pHat = 0.0; c.f = vec3(0.0); }
    return c;
  }
  vec3 q = pointOnEmitter(e, y);
  if (e.type == EMITTER_DISTANT) {
    float cosX = dot(s.normal, q);
    if (cosX <= 0.0) return c;
    c.toLight = q;
    c.distance = INF;
    c.f = brdf * e.radiance * cosX;
  } else {
    vec3 w = q - s.position;
    float d2 = dot(w, w);
    if (!(d2 > 0.0)) return c;
    float d = sqrt(d2);
    vec3 dir = w * (1.0 / d);
    float cosX = dot(s.normal, dir);
    if (cosX <= 0.0) return c;
    float g;
    if (e.type == EMITTER_POINT) g = cosX / d2;
    else if (e.type == EMITTER_VPL) g = min(cosX * max(0.0, dot(e.n, -dir)) / d2, F.vplClamp);
    else if (e.type == EMITTER_SPHERE) {
      vec3 ny = safeNormalize(q - e.p);
      g = cosX * max(0.0, dot(ny, -dir)) / d2;
    } else g = cosX * max(0.0, dot(e.n, -dir)) / d2;
    if (g <= 0.0) return c;
    c.toLight = dir;
    c.distance = d;
    c.f = brdf * emitterRadianceAt(e, y) * g;
    if (e.shaped) c.f *= shapingFactor(e, -dir);
  }
  c.pHat = luminance(c.f);
  if (!(c.pHat > 0.0) || isinf(c.pHat) || isnan(c.pHat)) { c.pHat = 0.0; c.f = vec3(0.0); }
  return c;
}

LightContribution evaluateEmitter(Surface s, LightSample y, bool prev) {
  if (sampleEmpty(y) || !s.valid) return noContribution();
  return evaluateEmitterOf(s, loadEmitter(y.emitter, prev), y);
}

#endif
