// Emitters of one frame, statement for statement renderers/native_common/emitters.cpp: the
// records of docs/interchange.md (20 floats = 5 vec4), the alias-table pick, the point on the
// emitter, the source pdf and the unshadowed contribution f_q(y) with p_hat = luminance(f).
#ifndef VR_EMITTERS_GLSL
#define VR_EMITTERS_GLSL

const int EMITTER_RECT = 0, EMITTER_DISK = 1, EMITTER_SPHERE = 2, EMITTER_DISTANT = 3,
          EMITTER_POINT = 4, EMITTER_TRIANGLE = 5, EMITTER_VPL = 6;

struct Emitter {
  int type;
  vec3 p, a, b, n, radiance;
  float param, measure, power, source;
};

Emitter unpackEmitter(vec4 r0, vec4 r1, vec4 r2, vec4 r3, vec4 r4) {
  Emitter e;
  e.type = int(r0.x);
  e.p = r0.yzw;
  e.a = r1.xyz;
  e.b = vec3(r1.w, r2.x, r2.y);
  e.n = vec3(r2.z, r2.w, r3.x);
  e.radiance = r3.yzw;
  e.param = r4.x; e.measure = r4.y; e.power = r4.z; e.source = r4.w;
  return e;
}

// prev: the previous frame's records (temporal reuse evaluates p_hat there).
Emitter loadEmitter(int i, bool prev) {
  int k = 5 * i;
  if (prev) return unpackEmitter(prevEmitterData[k], prevEmitterData[k + 1], prevEmitterData[k + 2], prevEmitterData[k + 3], prevEmitterData[k + 4]);
  return unpackEmitter(emitterData[k], emitterData[k + 1], emitterData[k + 2], emitterData[k + 3], emitterData[k + 4]);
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

float sourcePdf(LightSample y) {
  if (sampleEmpty(y) || F.totalPower <= 0.0) return 0.0;
  Emitter e = loadEmitter(y.emitter, false);
  float pick = max(0.0, e.power) / F.totalPower;
  if (e.type == EMITTER_RECT || e.type == EMITTER_DISK || e.type == EMITTER_SPHERE || e.type == EMITTER_TRIANGLE)
    return e.measure > 0.0 ? pick / e.measure : 0.0;
  if (e.type == EMITTER_DISTANT) return e.measure > 0.0 ? pick / e.measure : pick;
  return pick;   // point, VPL: a delta position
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
  return e.p;
}

LightContribution noContribution() {
  LightContribution c;
  c.f = vec3(0.0); c.pHat = 0.0; c.toLight = vec3(0.0); c.distance = 0.0;
  return c;
}

// f_q(y) and p_hat_q(y) at surface s with the current (prev = false) or previous frame's emitters.
LightContribution evaluateEmitter(Surface s, LightSample y, bool prev) {
  LightContribution c = noContribution();
  if (sampleEmpty(y) || !s.valid) return c;
  Emitter e = loadEmitter(y.emitter, prev);
  vec3 brdf = s.albedo * (1.0 / float(PI));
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
    c.f = brdf * e.radiance * g;
  }
  c.pHat = luminance(c.f);
  if (!(c.pHat > 0.0) || isinf(c.pHat) || isnan(c.pHat)) { c.pHat = 0.0; c.f = vec3(0.0); }
  return c;
}

#endif
