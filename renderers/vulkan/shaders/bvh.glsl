// The portable traversal ("bvh-compute"): the host builds a binned-SAH BVH over all world-space
// triangles of the frame (src/bvh.cpp) and flattens it; this file traverses it in the shader.
// Node i: nodes[2i] = (bounds min, first child or first triangle), nodes[2i+1] = (bounds max,
// triangle count; 0 for an inner node whose children are adjacent). Triangles: see trace.glsl.
#ifndef VR_BVH_GLSL
#define VR_BVH_GLSL

#define BVH_STACK 64

// Moller-Trumbore, both faces (Embree's default: no back-face culling). t in (tmin, tmax).
bool hitTriangle(vec3 o, vec3 d, int t, float tmin, float tmax, out float tHit) {
  vec3 v0 = tris[TRIANGLE_VEC4S * t].xyz, v1 = tris[TRIANGLE_VEC4S * t + 1].xyz, v2 = tris[TRIANGLE_VEC4S * t + 2].xyz;
  vec3 e1 = v1 - v0, e2 = v2 - v0;
  vec3 pv = cross(d, e2);
  float det = dot(e1, pv);
  tHit = 0.0;
  if (det == 0.0) return false;
  float inv = 1.0 / det;
  vec3 tv = o - v0;
  float u = dot(tv, pv) * inv;
  if (u < 0.0 || u > 1.0) return false;
  vec3 qv = cross(tv, e1);
  float v = dot(d, qv) * inv;
  if (v < 0.0 || u + v > 1.0) return false;
  tHit = dot(e2, qv) * inv;
  return tHit > tmin && tHit < tmax;
}

bool hitBox(vec3 o, vec3 invD, vec3 bmin, vec3 bmax, float tmin, float tmax, out float tEnter) {
  vec3 t0 = (bmin - o) * invD, t1 = (bmax - o) * invD;
  vec3 lo = min(t0, t1), hi = max(t0, t1);
  tEnter = max(max(lo.x, lo.y), max(lo.z, tmin));
  float tExit = min(min(hi.x, hi.y), min(hi.z, tmax));
  return tEnter <= tExit;
}

vec3 safeInverse(vec3 d) {
  const float tiny = 1e-30;
  return vec3(1.0 / (abs(d.x) > tiny ? d.x : (d.x < 0.0 ? -tiny : tiny)),
              1.0 / (abs(d.y) > tiny ? d.y : (d.y < 0.0 ? -tiny : tiny)),
              1.0 / (abs(d.z) > tiny ? d.z : (d.z < 0.0 ? -tiny : tiny)));
}

// anyHit: stop at the first hit (shadow rays); else the closest one (primary and light paths).
Hit traceBvh(vec3 o, vec3 d, float tmin, float tmax, bool anyHit) {
  Hit h;
  h.valid = false; h.t = tmax; h.mesh = -1; h.prim = 0; h.tri = -1;
  if (F.triangleCount == 0) return h;   // no tree: the node buffer holds a placeholder
  vec3 invD = safeInverse(d);
  int stack[BVH_STACK];
  int sp = 0;
  int node = 0;
  float tEnter;
  if (!hitBox(o, invD, nodes[0].xyz, nodes[1].xyz, tmin, tmax, tEnter)) return h;
  while (true) {
    vec4 a = nodes[BVH_NODE_VEC4S * node], b = nodes[BVH_NODE_VEC4S * node + 1];
    int first = floatBitsToInt(a.w), count = floatBitsToInt(b.w);
    if (count > 0) {
      for (int t = first; t < first + count; ++t) {
        float th;
        if (hitTriangle(o, d, t, tmin, h.t, th)) {
          h.valid = true; h.t = th; h.tri = t;
          if (anyHit) return h;
        }
      }
    } else {
      int l = first, r = first + 1;
      float tl, tr;
      bool hl = hitBox(o, invD, nodes[BVH_NODE_VEC4S * l].xyz, nodes[BVH_NODE_VEC4S * l + 1].xyz, tmin, h.t, tl);
      bool hr = hitBox(o, invD, nodes[BVH_NODE_VEC4S * r].xyz, nodes[BVH_NODE_VEC4S * r + 1].xyz, tmin, h.t, tr);
      if (hl && hr) {
        int nearN = tl <= tr ? l : r, farN = tl <= tr ? r : l;
        if (sp < BVH_STACK) stack[sp++] = farN;
        node = nearN;
        continue;
      }
      if (hl) { node = l; continue; }
      if (hr) { node = r; continue; }
    }
    // pop, skipping nodes the closest hit so far has passed
    bool found = false;
    while (sp > 0) {
      int n = stack[--sp];
      float tn;
      if (hitBox(o, invD, nodes[BVH_NODE_VEC4S * n].xyz, nodes[BVH_NODE_VEC4S * n + 1].xyz, tmin, h.t, tn)) { node = n; found = true; break; }
    }
    if (!found) break;
  }
  return h;
}

#endif
